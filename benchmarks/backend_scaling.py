"""Back-end cost by swarm size (issue #21): milliseconds per ``update()`` at 5 / 20 / 50 / 100 / 200 UAVs.

Each swarm is synthetic, on a 1920x1080 image: groups of about ten UAVs, each group flying a smooth path (its
velocity an Ornstein-Uhlenbeck process, reflected at the image border) with its members holding slowly drifting
offsets, so groups cross one another; the detections are the boxes with detector-like jitter (centre noise 5 % of
the box size, size noise 5 %), 5 % misses, 10 % of the hits scored low (the low-confidence stage), and about 2 % of
the swarm size in false positives per frame. Same scene for every tracker.

Trackers: ``sctmot`` (torch SMTP), ``sctmot-onnx`` (the onnxruntime SMTP, ``OnnxPredictor(cached_export("smtp"))``),
``sctmot-kalman``, boxmot ``bytetrack`` and roboflow ``rf-bytetrack`` (library defaults). Torch and onnxruntime
run with one intra-op thread. A round runs every tracker over the whole scene (a fresh tracker each, the order
rotated from round to round so a burst of other work hits them all); the time is the sum of the ``update`` calls
over the frames after the warm-up frames, divided by their number; the table shows the median over rounds (wall
time, and the process's CPU time, which leaves out the time other processes held the core), the ratio to boxmot
ByteTrack measured in the same rounds, and the log-log slope of each tracker's time from 50 to 200 and from 100 to
200 UAVs (1: linear).

``--profile N`` prints instead the cProfile top entries of one tracker's ``update`` (``--profile-tracker``,
default ``sctmot``) over the scene of N UAVs.

Usage:
    python benchmarks/backend_scaling.py [--sizes 5,20,50,100,200] [--frames 300] [--rounds 3] [--json PATH]
    python benchmarks/backend_scaling.py --profile 200 [--profile-tracker sctmot]
"""

from __future__ import annotations

import argparse
import cProfile
import math
import os
import platform
import pstats
import time
from collections.abc import Callable
from datetime import datetime, timezone

import numpy as np
import torch

from sctmot.io.report import Column, format_table, write_json

SIZE = (1920, 1080)
TRACKERS_ALL = ("sctmot", "sctmot-onnx", "sctmot-kalman", "bytetrack", "rf-bytetrack")
REFERENCE = "bytetrack"


def swarm_scene(n: int, frames: int, seed: int = 0, size: tuple[int, int] = SIZE) -> list[np.ndarray]:
    """Per-frame detections ``(M, 5)`` ``[x1, y1, x2, y2, score]`` of a synthetic swarm of ``n`` UAVs."""
    rng = np.random.default_rng([seed, n])
    w, h = size
    lo, hi = np.array([60.0, 60.0]), np.array([w - 60.0, h - 60.0])
    groups = max(1, round(n / 10))
    member = rng.integers(0, groups, n)
    g_pos = rng.uniform(lo + 100, hi - 100, (groups, 2))
    g_vel = rng.normal(0, 4.0, (groups, 2))
    offset = rng.normal(0, 45.0, (n, 2))
    box = rng.uniform(10.0, 36.0, n)
    out = []
    for _ in range(frames):
        g_vel = 0.97 * g_vel + rng.normal(0, 0.35, (groups, 2))
        g_pos = g_pos + g_vel
        low, high = g_pos < lo + 100, g_pos > hi - 100  # reflect at the border (groups stay in the image)
        g_vel = np.where(low, np.abs(g_vel), np.where(high, -np.abs(g_vel), g_vel))
        offset = 0.995 * offset + rng.normal(0, 0.6, (n, 2))
        pos = np.clip(g_pos[member] + offset, lo, hi)
        hit = rng.random(n) > 0.05
        m = int(hit.sum())
        s = box[hit, None] * rng.uniform(0.95, 1.05, (m, 2))
        c = pos[hit] + rng.normal(0, 0.05, (m, 2)) * box[hit, None]
        score = np.where(rng.random(m) < 0.1, rng.uniform(0.15, 0.5, m), rng.uniform(0.55, 0.95, m))
        fp = rng.poisson(0.02 * n + 0.1)
        fc, fs = rng.uniform(lo, hi, (fp, 2)), rng.uniform(10.0, 36.0, (fp, 1)) * np.ones((1, 2))
        c, s = np.vstack([c, fc]), np.vstack([s, fs])
        score = np.concatenate([score, rng.uniform(0.15, 0.75, fp)])
        order = rng.permutation(len(c))
        out.append(np.column_stack([c - s / 2, c + s / 2, score])[order])
    return out


def factories() -> dict[str, Callable[[], object]]:
    """A fresh tracker per name (models are loaded once and shared)."""
    import sctmot.tracking.baselines  # noqa: F401  registers the baselines
    from sctmot.export.runtime import OnnxPredictor, cached_export
    from sctmot.tracking import TRACKERS, SCTTracker, TrackerConfig
    from sctmot.tracking.tracker import shared_predictor

    smtp, kalman = shared_predictor("smtp"), shared_predictor("kalman")
    onnx = OnnxPredictor(cached_export("smtp"), threads=1)
    return {
        "sctmot": lambda: SCTTracker(TrackerConfig(), SIZE, predictor=smtp),
        "sctmot-onnx": lambda: SCTTracker(TrackerConfig(), SIZE, predictor=onnx),
        "sctmot-kalman": lambda: SCTTracker(TrackerConfig(predictor="kalman"), SIZE, predictor=kalman),
        "bytetrack": lambda: TRACKERS.get("bytetrack").from_params(SIZE, {}),
        "rf-bytetrack": lambda: TRACKERS.get("rf-bytetrack").from_params(SIZE, {}),
    }


def time_run(make: Callable[[], object], frames: list[np.ndarray], warmup: int) -> tuple[float, float]:
    """Milliseconds per ``update`` over ``frames[warmup:]`` (a fresh tracker runs every frame): wall time, and this
    process's CPU time (which leaves out the time other processes held the core)."""
    tracker = make()
    wall = cpu = 0.0
    for i, dets in enumerate(frames):
        t, c = time.perf_counter(), time.process_time()
        tracker.update(dets)
        dt, dc = time.perf_counter() - t, time.process_time() - c
        if i >= warmup:
            wall, cpu = wall + dt, cpu + dc
    n = max(len(frames) - warmup, 1)
    return 1e3 * wall / n, 1e3 * cpu / n


def slope(t: dict[int, float], a: int, b: int) -> float:
    """``d log t / d log n`` between swarm sizes ``a`` and ``b``."""
    if a not in t or b not in t:
        return float("nan")
    return math.log(t[b] / t[a]) / math.log(b / a)


def measure(sizes: list[int], names: list[str], frames: int, rounds: int, warmup: int) -> tuple[list[dict], dict]:
    make = factories()
    rows, slopes = [], {}
    per_name: dict[str, dict[int, float]] = {name: {} for name in names}
    per_name_cpu: dict[str, dict[int, float]] = {name: {} for name in names}
    for n in sizes:
        scene = swarm_scene(n, frames)
        for name in names:  # untimed: library start-up, first-call kernels
            time_run(make[name], scene[: warmup + 5], warmup)
        times: dict[str, list[float]] = {name: [] for name in names}
        cpu: dict[str, list[float]] = {name: [] for name in names}
        for r in range(rounds):
            order = names[r % len(names) :] + names[: r % len(names)]
            for name in order:
                wall_ms, cpu_ms = time_run(make[name], scene, warmup)
                times[name].append(wall_ms)
                cpu[name].append(cpu_ms)
        ref = float(np.median(times[REFERENCE])) if REFERENCE in times else float("nan")
        dets = float(np.mean([len(d) for d in scene]))
        for name in names:
            ms, cpu_ms = float(np.median(times[name])), float(np.median(cpu[name]))
            per_name[name][n], per_name_cpu[name][n] = ms, cpu_ms
            rows.append({"tracker": name, "uavs": n, "dets": dets, "ms": ms, "cpu_ms": cpu_ms, "x_bytetrack": ms / ref,
                         "rounds_ms": times[name], "rounds_cpu_ms": cpu[name]})  # fmt: skip
        print(f"  {n} UAVs: " + ", ".join(f"{k} {per_name[k][n]:.2f}" for k in names), flush=True)
    for name in names:
        t, c = per_name[name], per_name_cpu[name]
        slopes[name] = {"50-200": slope(t, 50, 200), "100-200": slope(t, 100, 200),
                        "cpu 50-200": slope(c, 50, 200), "cpu 100-200": slope(c, 100, 200)}  # fmt: skip
    return rows, slopes


def profile(n: int, name: str, frames: int, warmup: int, top: int) -> None:
    scene = swarm_scene(n, frames)
    tracker = factories()[name]()
    for dets in scene[:warmup]:
        tracker.update(dets)
    prof = cProfile.Profile()
    t = time.perf_counter()
    prof.enable()
    for dets in scene[warmup:]:
        tracker.update(dets)
    prof.disable()
    ms = 1e3 * (time.perf_counter() - t) / max(len(scene) - warmup, 1)
    print(f"{name} at {n} UAVs: {ms:.2f} ms per update under cProfile ({len(scene) - warmup} frames)")
    for key in ("tottime", "cumulative"):
        pstats.Stats(prof).strip_dirs().sort_stats(key).print_stats(top)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="5,20,50,100,200", help="Swarm sizes (UAVs), comma-separated.")
    ap.add_argument("--trackers", default=",".join(TRACKERS_ALL), help=f"Subset of {', '.join(TRACKERS_ALL)}.")
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--warmup", type=int, default=20, help="Leading frames of each run not timed.")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--profile", type=int, default=0, metavar="N", help="Profile the tracker at N UAVs instead.")
    ap.add_argument("--profile-tracker", default="sctmot", choices=TRACKERS_ALL)
    ap.add_argument("--top", type=int, default=25, help="cProfile entries shown per ordering.")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    torch.set_num_threads(1)
    if args.profile:
        profile(args.profile, args.profile_tracker, args.frames, args.warmup, args.top)
        return
    sizes = [int(s) for s in args.sizes.split(",") if s.strip()]
    names = [t.strip() for t in args.trackers.split(",") if t.strip()]
    unknown = sorted(set(names) - set(TRACKERS_ALL))
    if unknown:
        ap.error(f"unknown trackers {unknown}; known: {', '.join(TRACKERS_ALL)}")
    load_before = os.getloadavg()
    start = datetime.now(timezone.utc).isoformat(timespec="seconds")
    rows, slopes = measure(sizes, names, args.frames, args.rounds, args.warmup)
    load_after = os.getloadavg()
    cols = [Column("tracker", width=15, fmt="", align="<"), Column("uavs", width=6, fmt="d"),
            Column("dets", "dets/frame", width=12, fmt=".1f"), Column("ms", "ms/frame", width=10),
            Column("cpu_ms", "cpu ms", width=9), Column("x_bytetrack", "x ByteTrack", width=13)]  # fmt: skip
    print(format_table(sorted(rows, key=lambda r: (names.index(r["tracker"]), r["uavs"])), cols))
    print("\nlog-log slope of ms/frame, 50->200 and 100->200 (cpu ms in brackets):")
    for k, v in slopes.items():
        print(f"  {k:15s} {v['50-200']:.2f} ({v['cpu 50-200']:.2f})  {v['100-200']:.2f} ({v['cpu 100-200']:.2f})")
    print(f"load average before {load_before[0]:.2f}, after {load_after[0]:.2f} ({os.cpu_count()} cores)")
    if args.json:
        doc = {"date": start, "machine": platform.processor() or platform.machine(), "cores": os.cpu_count(),
               "torch_threads": torch.get_num_threads(), "frames": args.frames, "warmup": args.warmup,
               "rounds": args.rounds, "load_before": load_before, "load_after": load_after, "rows": rows,
               "slopes": slopes}  # fmt: skip
        print(f"wrote {write_json(args.json, doc)}")


if __name__ == "__main__":
    main()
