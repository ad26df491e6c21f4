"""The online pipeline with and without TG-STFF: detection recall by UAV size and tracking scores, same sequences.

Each detector of ``--detectors`` (weights; a file whose config names a fusion is fed the tracker's priors and the
tracklets' RoI histories online, :mod:`sctmot.models.fusion.history`) runs the whole pipeline (detector, appearance
branch, tracker, CMC: the defaults of ``configs/pipeline.yaml``) over every sequence; the detections each frame
gave the tracker are scored against the gt (recall at the tracker's low/high thresholds by ``sqrt(w h)`` size
bin and for low-contrast UAVs, AP50), and the tracks with HOTA / IDF1 / MOTA / IDSW. Every row runs on the torch
back-end (a fused detector runs only there).

Usage:
    python benchmarks/fusion_tracking.py --seqs data/synthswarm/test \\
        --detectors detector-nano-synthswarm,runs/fusion/detector-tgstff.safetensors [--set tracker.association=iou] \\
        --json runs/fusion/test.json
"""

from __future__ import annotations

import argparse

import torch

from sctmot.bench.fusion import FUSION_COLUMNS, fusion_row
from sctmot.config import parse_overrides
from sctmot.io.mot import discover_sequences
from sctmot.io.report import format_table, write_json


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seqs", required=True, help="Root of sequences with images and gt.")
    ap.add_argument("--detectors", default="detector-nano-synthswarm")
    ap.add_argument("--limit", type=int, default=None, help="Use the first N sequences.")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="PipelineConfig override for every row, e.g. tracker.association=iou.")  # fmt: skip
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    overrides = parse_overrides(args.set, "--set")
    torch.set_num_threads(args.threads)
    seqs = discover_sequences(args.seqs)[: args.limit]
    rows = []
    for spec in args.detectors.split(","):
        rows.append(fusion_row(spec, seqs, overrides))
        print(rows[-1], flush=True)
    print(format_table(rows, FUSION_COLUMNS))
    print(
        f"{len(seqs)} sequences of {args.seqs}; recall (IoU 0.5, by sqrt(w h) px; low contrast: < 0.08, "
        "sctmot.eval.detection.gt_contrast) at the tracker's low threshold (R) and at its high one (high R)"
    )
    if args.json:
        write_json(args.json, {"seqs": args.seqs, "detectors": args.detectors, "set": args.set, "rows": rows})


if __name__ == "__main__":
    main()
