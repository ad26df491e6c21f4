"""The detector's NMS IoU against tracking: HOTA, IDSW and the kinds of identity switch per NMS threshold.

In a dense swarm the UAVs overlap on the image; class-agnostic NMS at a low IoU (the paper's 0.1) drops all but
one of a stack of overlapping UAVs, and the tracker loses the others. For each ``--nms`` value this runs the bundled
detector (PyTorch, its other settings kept) over the sequences, tracks its detections with the default pipeline
(appearance branch, CMC, SMTP: ``sctmot track --detections``) and scores them, with the identity switches by kind
(:mod:`sctmot.eval.switches`). Pick the value on training sequences, score it on the test split.

Usage:
    python benchmarks/nms_tracking.py --seqs data/synthswarm/train --n-seqs 8 --nms 0.1,0.2,0.3,0.45 \\
        --out runs/nms [--json runs/nms/nms.json]
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path


def main() -> None:
    from sctmot.eval.mot_metrics import evaluate_tables, load_eval_inputs
    from sctmot.io.frames import MotSequenceSource
    from sctmot.io.mot import discover_sequences
    from sctmot.io.report import Column, format_table, write_json
    from sctmot.models.detector import load_detector
    from sctmot.pipeline import PipelineConfig, detect_sequences, run_track
    from sctmot.threads import passive_openmp

    passive_openmp()
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seqs", required=True, help="Root of MOT sequences with images and gt.")
    ap.add_argument("--n-seqs", type=int, default=0, help="Use this many sequences, evenly spread (0: all).")
    ap.add_argument("--nms", default="0.1,0.2,0.3,0.45", help="Comma-separated NMS IoU thresholds.")
    ap.add_argument("--out", required=True, help="Folder for the detection and result files.")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()

    seqs = discover_sequences(args.seqs)
    if args.n_seqs and args.n_seqs < len(seqs):
        step = len(seqs) / args.n_seqs
        seqs = [seqs[int(i * step)] for i in range(args.n_seqs)]
    sources = [MotSequenceSource(s.path) for s in seqs]
    cfg = PipelineConfig()
    rows = []
    for nms in [float(v) for v in args.nms.split(",")]:
        out = Path(args.out) / f"nms{nms:g}"
        det = load_detector(cfg.detector).fuse_for_inference()
        det.cfg.nms_iou = nms
        t = time.perf_counter()
        n_det, frames = detect_sequences(det, sources, out / "det", min_score=cfg.min_score, progress=False)
        t_det = time.perf_counter() - t
        run_track([s.path for s in seqs], out / "res", cfg, detections=out / "det", progress=False)
        switches: list = []
        scores = evaluate_tables(*load_eval_inputs(args.seqs, out / "res", [s.name for s in seqs]), switches=switches)
        kinds = [s.kind for s in switches]
        row = {"nms": nms, "detections": n_det, **scores["combined"]}
        row |= {k: kinds.count(k) for k in ("jump", "new", "return")} | {"detect_s": round(t_det, 1)}
        rows.append(row)
        print(f"nms {nms:g}: HOTA {row['HOTA']:.2f} IDSW {row['IDSW']} ({n_det} detections, {frames} frames)")
    cols = [Column("nms", fmt=".2f"), Column("detections", width=11, fmt="d")]
    cols += [Column(k, fmt=".2f") for k in ("HOTA", "DetA", "AssA", "MOTA", "IDF1")]
    cols += [Column(k, width=7, fmt="d") for k in ("IDSW", "FP", "FN", "jump", "new", "return")]
    print(format_table(rows, cols))
    if args.json:
        meta = {"seqs": [s.name for s in seqs], "machine": platform.processor() or platform.machine()}
        write_json(args.json, {"rows": rows, **meta})


if __name__ == "__main__":
    main()
