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
from dataclasses import replace
from pathlib import Path

import torch

from sctmot.config import parse_overrides, with_overrides
from sctmot.eval.detection import FrameResult, gt_contrast, summarize
from sctmot.eval.mot_metrics import evaluate_tables
from sctmot.io.mot import MotTable, discover_sequences
from sctmot.io.report import Column, format_table, write_json
from sctmot.models.detector.data import gt_xyxy
from sctmot.pipeline import Pipeline, PipelineConfig

LOW_CONTRAST = ("contrast low", "<8 contrast low")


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
    gts = {s.name: (s.load_gt(), s.info) for s in seqs}
    rows = []
    for spec in args.detectors.split(","):
        cfg = with_overrides(PipelineConfig(), overrides)
        pipe = Pipeline(replace(cfg, detector=spec, backend="torch"))  # every row on one back-end
        frames, tracks = [], {}
        for s in seqs:
            gt = gts[s.name][0]
            parts = []
            for out, image in pipe.frames(s.path):
                d, g = out.detections, gt_xyxy(gt.at_frame(out.frame))
                frames.append(FrameResult(g, d[:, :4], d[:, 4], gt_contrast(image, g)))
                parts.append(out.table())
            tracks[s.name] = MotTable.concat(parts) if parts else MotTable.empty()
        hi, lo = pipe.tracker.config.high_thresh, pipe.tracker.config.low_thresh
        rep = summarize(frames, {"low": lo, "high": hi})
        sc = evaluate_tables(gts, tracks)["combined"]
        row = {"detector": Path(spec).stem, "AP50": 100 * rep.ap50,
               **{f"R{b}": 100 * rep.recall[f"low@{lo:g}"][b] for b in ("<8", "8-16", "16-32", "all")},
               **{f"H{b}": 100 * rep.recall[f"high@{hi:g}"][b] for b in ("<8", "all")},
               **{f"{t}{b}": 100 * rep.recall[f"{n}@{v:g}"][b] for t, n, v in (("R", "low", lo), ("H", "high", hi))
                  for b in LOW_CONTRAST},
               **{k: sc[k] for k in ("HOTA", "IDF1", "MOTA", "IDSW")}}  # fmt: skip
        rows.append(row)
        print(row, flush=True)
    cols = [Column("detector", "detector", 30, "", "<"), Column("AP50", "AP50", 6),
            *(Column(f"R{b}", f"R{b}", 8) for b in ("<8", "8-16", "16-32", "all")),
            *(Column(f"H{b}", f"high R{b}", 10) for b in ("<8", "all")),
            *(Column(f"{t}{b}", f"{'high ' if t == 'H' else ''}R {b}", 23) for t in "RH" for b in LOW_CONTRAST),
            *(Column(k, k, 6, "d" if k == "IDSW" else ".2f") for k in ("HOTA", "IDF1", "MOTA", "IDSW"))]  # fmt: skip
    print(format_table(rows, cols))
    print(
        f"{len(seqs)} sequences of {args.seqs}; recall (IoU 0.5, by sqrt(w h) px; low contrast: < 0.08, "
        "sctmot.eval.detection.gt_contrast) at the tracker's low threshold (R) and at its high one (high R)"
    )
    if args.json:
        write_json(args.json, {"seqs": args.seqs, "detectors": args.detectors, "set": args.set, "rows": rows})


if __name__ == "__main__":
    main()
