"""Pipeline frame rate against detector-only frame rate, per back-end, in one process (the #18 speed target).

For each back-end (``--backend``, repeatable: ``auto``, ``torch``, ``onnxruntime``), builds ``Pipeline`` with the
defaults (appearance branch, SMTP, sparse CMC; ``--no-appearance`` for motion only) and, per sequence of ``--seqs``
(frames read before the clock starts, at most ``--frames`` each), times ``pipe.detector.detect`` over the frames and
then ``pipe.step`` over the same frames (detector + appearance + CMC + tracker), alternating the two ``--rounds``
times and keeping each one's fastest round. The ratio pipeline fps / detector fps is the share of frame time the
detector keeps; ``tracker ms`` is the difference per frame.

Usage:
    python benchmarks/pipeline_speed.py --seqs data/synthswarm/test [--backend auto --backend torch] [--frames 100]
        [--threads 0] [--no-appearance] [--json runs/bench/pipeline_speed.json]
"""

from __future__ import annotations

import argparse
import os
import platform
import time


def main() -> None:
    from sctmot.threads import passive_openmp

    passive_openmp()  # as the sctmot command runs, before torch starts
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seqs", required=True)
    ap.add_argument("--backend", action="append", default=None)
    ap.add_argument("--frames", type=int, default=100, help="Frames per sequence (from the first).")
    ap.add_argument("--threads", type=int, default=0, help="PipelineConfig.threads (0: one per core).")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--no-appearance", action="store_true")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()

    from sctmot.io.frames import MotSequenceSource
    from sctmot.io.mot import discover_sequences
    from sctmot.io.report import Column, format_table, write_json
    from sctmot.pipeline import DEFAULT_APPEARANCE, Pipeline, PipelineConfig

    seqs = discover_sequences(args.seqs)
    clips = []
    for s in seqs:
        frames = []
        for _, image in MotSequenceSource(s.path):
            frames.append(image)
            if len(frames) == args.frames:
                break
        clips.append((s.name, frames))
    n = sum(len(f) for _, f in clips)
    rows = []
    for backend in args.backend or ["auto", "torch"]:
        cfg = PipelineConfig(backend=backend, threads=args.threads,
                             appearance=None if args.no_appearance else DEFAULT_APPEARANCE)  # fmt: skip
        pipe = Pipeline(cfg)
        pipe.detector.detect(clips[0][1][0])  # warm-up
        best = {"detector": float("inf"), "pipeline": float("inf")}
        for _ in range(args.rounds):
            t = time.perf_counter()
            for _, frames in clips:
                for image in frames:
                    pipe.detector.detect(image)
            best["detector"] = min(best["detector"], time.perf_counter() - t)
            t = time.perf_counter()
            for _, frames in clips:
                pipe.reset()
                for image in frames:
                    pipe.step(image)
            best["pipeline"] = min(best["pipeline"], time.perf_counter() - t)
        det_fps, pipe_fps = n / best["detector"], n / best["pipeline"]
        rows.append({"backend": backend, "detector": type(pipe.detector).__name__, "det_fps": det_fps,
                     "pipe_fps": pipe_fps, "ratio": pipe_fps / det_fps,
                     "tracker_ms": 1000 * (best["pipeline"] - best["detector"]) / n})  # fmt: skip
    cols = [Column("backend", width=12, fmt="", align="<"), Column("detector", width=15, fmt="", align="<"),
            Column("det_fps", "detector fps", 13, ".1f"), Column("pipe_fps", "pipeline fps", 13, ".1f"),
            Column("ratio", "ratio", 7, ".2f"), Column("tracker_ms", "rest ms/frame", 14, ".2f")]  # fmt: skip
    print(format_table(rows, cols))
    print(f"{n} frames of {len(clips)} sequences, {args.rounds} rounds, appearance {not args.no_appearance}")
    if args.json:
        meta = {"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(), "frames": n,
                "seqs": args.seqs, "threads": args.threads, "appearance": not args.no_appearance,
                "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY")}  # fmt: skip
        write_json(args.json, {"meta": meta, "rows": rows})


if __name__ == "__main__":
    main()
