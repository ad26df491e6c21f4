"""Pipeline frame rate against detector-only frame rate, per back-end, in one process (the #18 speed target).

For each back-end (``--backend``, repeatable: ``auto``, ``torch``, ``onnxruntime``), builds ``Pipeline`` with the
defaults (appearance branch, SMTP, sparse CMC; ``--no-appearance`` for motion only) and, per sequence of ``--seqs``
(frames read before the clock starts, at most ``--frames`` each), times ``pipe.detector.detect`` over the frames,
then ``pipe.step`` frame after frame (detector + appearance + CMC + tracker in one thread), then ``pipe.frames``
(what ``sctmot track`` runs: with ``overlap``, frame t+1 is detected in a second thread while frame t is tracked),
alternating the three ``--rounds`` times and keeping each one's fastest round. The ratio pipeline fps / detector
fps is the share of frame time the detector keeps; ``rest ms`` is the serial pipeline's time per frame beyond the
detector's.

Usage:
    python benchmarks/pipeline_speed.py --seqs data/synthswarm/test [--backend auto --backend torch] [--frames 100]
        [--threads 0] [--load 1] [--no-appearance] [--set cmc.verify=false] [--json runs/bench/pipeline_speed.json]
"""

from __future__ import annotations

import argparse
import os
import platform
import time


def time_runs(pipe, clips: list[list], rounds: int) -> dict[str, float]:
    """Fastest seconds over ``rounds`` of the detector alone, ``step`` frame after frame and ``frames`` (overlap),
    over every clip's frames, the three alternating."""

    def detector() -> None:
        for frames in clips:
            for image in frames:
                pipe.detector.detect(image)

    def serial() -> None:
        for frames in clips:
            pipe.reset()
            for image in frames:
                pipe.step(image)

    def overlapped() -> None:
        for frames in clips:
            for _ in pipe.frames(enumerate(frames, 1)):
                pass

    runs = {"detector": detector, "serial": serial, "overlap": overlapped}
    best = dict.fromkeys(runs, float("inf"))
    for _ in range(rounds):
        for name, fn in runs.items():
            t = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t)
    return best


def main() -> None:
    from sctmot.threads import passive_openmp

    passive_openmp()  # as the sctmot command runs, before torch starts
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seqs", required=True)
    ap.add_argument("--backend", action="append", default=None)
    ap.add_argument("--frames", type=int, default=100, help="Frames per sequence (from the first).")
    ap.add_argument("--threads", type=int, default=0, help="PipelineConfig.threads (0: one per core).")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--load", type=int, default=0, help="Busy-looping processes beside the timed runs.")
    ap.add_argument("--no-appearance", action="store_true")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="Override a PipelineConfig field (dotted, e.g. cmc.verify=false); repeatable.")  # fmt: skip
    ap.add_argument("--json", default=None)
    args = ap.parse_args()

    from sctmot.bench.timer import busy_load
    from sctmot.config import parse_overrides, with_overrides
    from sctmot.io.frames import MotSequenceSource
    from sctmot.io.mot import discover_sequences
    from sctmot.io.report import Column, format_table, write_json
    from sctmot.pipeline import DEFAULT_APPEARANCE, Pipeline, PipelineConfig

    clips = []
    for s in discover_sequences(args.seqs):
        frames = []
        for _, image in MotSequenceSource(s.path):
            frames.append(image)
            if len(frames) == args.frames:
                break
        clips.append(frames)
    n = sum(len(f) for f in clips)
    rows = []
    for backend in args.backend or ["auto", "torch"]:
        cfg = PipelineConfig(backend=backend, threads=args.threads,
                             appearance=None if args.no_appearance else DEFAULT_APPEARANCE)  # fmt: skip
        pipe = Pipeline(with_overrides(cfg, parse_overrides(args.set, "--set")))
        pipe.detector.detect(clips[0][0])  # warm-up
        with busy_load(args.load):
            best = time_runs(pipe, clips, args.rounds)
        fps = {k: n / v for k, v in best.items()}
        rows.append({"backend": backend, "detector": type(pipe.detector).__name__, "det_fps": fps["detector"],
                     "serial_fps": fps["serial"], "serial_ratio": fps["serial"] / fps["detector"],
                     "pipe_fps": fps["overlap"], "ratio": fps["overlap"] / fps["detector"],
                     "rest_ms": 1000 * (best["serial"] - best["detector"]) / n})  # fmt: skip
    cols = [Column("backend", width=12, fmt="", align="<"), Column("detector", width=15, fmt="", align="<"),
            Column("det_fps", "detector fps", 13, ".1f"), Column("serial_fps", "serial fps", 11, ".1f"),
            Column("serial_ratio", "ratio", 7, ".2f"), Column("pipe_fps", "overlap fps", 12, ".1f"),
            Column("ratio", "ratio", 7, ".2f"), Column("rest_ms", "rest ms/frame", 14, ".2f")]  # fmt: skip
    print(format_table(rows, cols))
    print(f"{n} frames of {len(clips)} sequences, {args.rounds} rounds, appearance {not args.no_appearance}, "
          f"{args.load} busy process(es) beside")  # fmt: skip
    if args.json:
        meta = {"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(), "frames": n,
                "seqs": args.seqs, "threads": args.threads, "appearance": not args.no_appearance,
                "load": args.load, "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY"), "set": args.set}  # fmt: skip
        write_json(args.json, {"meta": meta, "rows": rows})


if __name__ == "__main__":
    main()
