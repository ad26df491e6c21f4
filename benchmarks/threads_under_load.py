"""The tracker's SMTP back-end with one torch thread vs torch's default pool, on a quiet and on a busy machine.

The tracker calls SMTP once per frame on a small batch (one swarm); with torch's default intra-op pool (one thread
per core) every call waits for all the pool's threads, and a thread that another process has pushed off its core
stalls the call. ``LearnedPredictor.threads`` (default 1) runs the tracker's predictor on one thread.

Runs ``sctmot`` tracking (update calls only, timed) on perturbed detections of UAVSwarm sequences, alternating
the two settings, first quiet, then with ``--load`` busy-looping processes started beside it.

Usage:
    python benchmarks/threads_under_load.py [--gt ../shared/data/uavswarm/train] [--seqs 4] [--load 2] [--json F]
"""

from __future__ import annotations

import argparse
import os
import platform

import torch

from sctmot.bench.backend import load_bench_inputs, perturbed_frames, run_tracker
from sctmot.bench.timer import busy_load
from sctmot.io.report import Column, format_table, write_json
from sctmot.tracking import SCTTracker, TrackerConfig, shared_predictor


def time_setting(frames, threads: int, rounds: int) -> float:
    """Median over ``rounds`` of the back-end milliseconds per frame with ``threads`` for SMTP (0: the pool)."""
    pred = shared_predictor("smtp")
    pred.threads = threads
    times = []
    for _ in range(rounds):
        run = run_tracker(lambda info: SCTTracker(TrackerConfig(), (info.im_width, info.im_height)), frames)
        times.append(run.ms_per_frame)
    pred.threads = 1
    return sorted(times)[len(times) // 2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--gt", default="../shared/data/uavswarm/train")
    ap.add_argument("--seqs", type=int, default=4, help="uavswarm-val sequences (evenly spread).")
    ap.add_argument("--load", type=int, default=2, help="Busy-looping processes in the loaded phase.")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    gts, _ = load_bench_inputs(args.gt, None, "uavswarm-val", limit=args.seqs)
    frames = perturbed_frames(gts, "medium", 0)
    pool = torch.get_num_threads()
    rows = []
    for phase in ("quiet", "loaded"):
        with busy_load(args.load if phase == "loaded" else 0):
            one, default = time_setting(frames, 1, args.rounds), time_setting(frames, 0, args.rounds)
        rows.append({"phase": phase, "one": one, "pool": default, "ratio": default / one})
    cols = [
        Column("phase", width=8, fmt="", align="<"),
        Column("one", "1 thread ms/frame", 18, ".2f"),
        Column("pool", f"{pool}-thread pool ms/frame", 24, ".2f"),
        Column("ratio", "pool / 1", 10, ".2f"),
    ]
    n = sum(len(f) for f, _ in frames.values())
    print(f"SMTP back-end, {len(frames)} uavswarm-val sequences, {n} frames, perturb medium seed 0, "
          f"{os.cpu_count()} cores, load {args.load} busy processes")  # fmt: skip
    print(format_table(rows, cols))
    if args.json:
        write_json(args.json, {"rows": rows, "frames": n, "pool_threads": pool, "load": args.load,
                               "machine": platform.platform()})  # fmt: skip


if __name__ == "__main__":
    main()
