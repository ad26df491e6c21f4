"""The tracker with and without appearance on the same detections: a grid of appearance settings, scored.

Embeds every sequence's confident detections once with the appearance branch (timed), then tracks the same
detection files with each setting of ``--grid`` (dotted TrackerConfig fields as JSON; ``{"appearance": false}``
is the motion-only tracker) with camera-motion compensation as the pipeline does, and prints HOTA, AssA, IDF1,
IDSW per setting, overall and for homogeneous vs mixed-airframe swarms (``synthswarm.json``). Pick settings on the
detector output of training sequences, then report them once on the test split.

Usage:
    python benchmarks/appearance_tracking.py --seqs data/synthswarm/train --detections runs/det/train \\
        --appearance runs/app/appearance-synthswarm.safetensors --json runs/app/grid-train.json \\
        [--grid '[{"appearance": false}, {}, {"appearance_weight": 2}]'] [--limit 8]
"""

from __future__ import annotations

import argparse
import json

from sctmot.bench.backend import SequenceEmbeddings, load_bench_inputs, pick_sequences, run_tracker
from sctmot.config import with_overrides
from sctmot.eval.association import mixed_airframes, swarm_kind
from sctmot.eval.mot_metrics import evaluate_tables
from sctmot.io.mot import discover_sequences
from sctmot.io.report import Column, format_table, write_json
from sctmot.models.appearance import load_appearance
from sctmot.pipeline import tracker_config
from sctmot.tracking import SCTTracker, TrackerConfig
from sctmot.tracking.cmc import CMCConfig

DEFAULT_GRID = (
    '[{"appearance": false}, {}, {"appearance_weight": 2.0}, {"appearance_weight": 4.0}, '
    '{"refind_similarity": 0.85}, {"refind_similarity": 0.9}, {"appearance_weight": 2.0, "refind_similarity": 0.9}]'
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seqs", required=True, help="Root of SynthSwarm sequences with images and gt.")
    ap.add_argument("--detections", required=True, help="Folder of <SEQ>.txt detection files.")
    ap.add_argument("--appearance", required=True, help="Appearance weights (path or bundled name).")
    ap.add_argument("--grid", default=DEFAULT_GRID, help="JSON list of TrackerConfig overrides, one row each.")
    ap.add_argument("--limit", type=int, default=None, help="Use this many sequences, evenly spread.")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    seqs = discover_sequences(args.seqs)
    if args.limit:
        seqs = pick_sequences(seqs, args.limit)
    names = {s.name for s in seqs}
    gts, frames = load_bench_inputs(args.seqs, args.detections, "all")
    gts = {k: v for k, v in gts.items() if k in names}
    frames = {k: v for k, v in frames.items() if k in names}
    branch = load_appearance(args.appearance)
    base = tracker_config(TrackerConfig(), branch)
    dirs = {s.name: s.path for s in seqs}
    embeds = SequenceEmbeddings(branch, dirs, base.high_thresh)
    kinds = {s.name: swarm_kind(mixed_airframes(s)) for s in seqs}
    rows = []
    for params in json.loads(args.grid):
        params = dict(params)
        use_app = params.pop("appearance", True)
        cfg = with_overrides(base, params, "--grid")
        run = run_tracker(lambda info, c=cfg: SCTTracker(c, (info.im_width, info.im_height)), frames, CMCConfig(),
                          dirs, embeds if use_app else None)  # fmt: skip
        label = json.dumps({**({} if use_app else {"appearance": False}), **params}) if params or not use_app else "{}"
        row = {"setting": label, "ms_per_frame": run.ms_per_frame}
        for group in ("all", "homogeneous", "mixed"):
            sel = {k: v for k, v in gts.items() if group == "all" or kinds[k] == group}
            if not sel:
                continue
            sc = evaluate_tables(sel, {k: run.results[k] for k in sel})["combined"]
            pre = "" if group == "all" else f"{group}_"
            row |= {f"{pre}{k}": sc[k] for k in ("HOTA", "AssA", "IDF1", "IDSW")}
        rows.append(row)
        print(f"{label}: HOTA {row['HOTA']:.2f} IDF1 {row['IDF1']:.2f} IDSW {row['IDSW']}", flush=True)
    cols = [Column("setting", "setting", 58, "", "<"),
            *(Column(k, k, 7, "d" if "IDSW" in k else ".2f") for k in ("HOTA", "AssA", "IDF1", "IDSW")),
            *(Column(f"{g}_{k}", f"{g[:4]} {k}", 10, "d" if k == "IDSW" else ".2f")
              for g in ("homogeneous", "mixed") for k in ("HOTA", "IDSW")),
            Column("ms_per_frame", "ms/frame", 9, ".2f")]  # fmt: skip
    print(format_table(rows, cols))
    n = sum(len(f) for f, _ in frames.values())
    print(
        f"{len(seqs)} sequences ({sum(v == 'mixed' for v in kinds.values())} mixed), {n} frames; appearance "
        f"{1000 * sum(embeds.seconds.values()) / n:.2f} ms/frame (in ms/frame of the rows with appearance)"
    )
    if args.json:
        write_json(args.json, {"seqs": args.seqs, "appearance": args.appearance, "rows": rows})


if __name__ == "__main__":
    main()
