"""``sctmot track`` on a batch of clips with one worker vs several (``--workers N``), wall clock of the whole command.

Simulates a batch of SynthSwarm clips (default 4 x 150 frames, 640x384, the ``synthswarm`` preset's test split,
seed 0; kept under ``--data`` and reused), then runs ``sctmot track DATA --out OUT`` once per case and round, the
cases alternated, and reports each case's median wall-clock seconds (start-up, model loading and worker spawning
included: what a user waits for) and its speed-up over the first case. The result files of every run must equal,
byte for byte, those of the first run on the same threads per worker (the benchmark fails otherwise); runs on
different thread counts are compared too, as rows that differ (torch's oneDNN convolutions round differently on
another thread count).

A case is ``W`` (``--workers W``, each worker's threads: the default) or ``W:T`` (``--workers W --threads T``);
default ``1`` (one worker: this process, torch's own thread count) and ``2`` (two processes, one thread each).

Usage:
    python benchmarks/track_workers.py [--clips 4] [--frames 150] [--case 1 --case 1:1 --case 2] [--rounds 3]
        [--data runs/bench/track-workers-clips] [--json runs/bench/track_workers.json]
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sctmot.io.report import Column, format_table, write_json


def clips(root: Path, n: int, frames: int, seed: int) -> Path:
    """``root`` holding ``n`` simulated clips of ``frames`` frames (rendered once; reused when they are there)."""
    from sctmot.sim import simulate_dataset

    stamp = root / f".clips-{n}x{frames}-seed{seed}"
    if not stamp.is_file():
        shutil.rmtree(root, ignore_errors=True)
        simulate_dataset(root, "synthswarm", seed=seed, sequences=n, frames=frames, splits=("test",), progress=True)
        stamp.write_text("")
    return root / "test"


def parse_case(text: str) -> tuple[int, int | None]:
    workers, _, threads = text.partition(":")
    return int(workers), (int(threads) if threads else None)


def threads_per_worker(workers: int, threads: int | None) -> int:
    """What each worker runs torch on: ``--threads``, else torch's own (the cores) in-process, else 1."""
    if threads:
        return threads
    return (os.cpu_count() or 1) if workers == 1 else 1


def rows_differing(a: dict[str, bytes], b: dict[str, bytes]) -> int:
    """Result rows of ``a`` that ``b`` does not hold (the files have as many rows: see the table's note)."""
    return sum(len(set(a[n].splitlines()) - set(b[n].splitlines())) for n in a)


def run_case(data: Path, out: Path, workers: int, threads: int | None) -> float:
    """Wall-clock seconds of one ``sctmot track`` run (its output to ``out``)."""
    cmd = [sys.executable, "-m", "sctmot", "track", str(data), "--out", str(out), "--workers", str(workers)]
    if threads is not None:
        cmd += ["--threads", str(threads)]
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clips", type=int, default=4)
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--case", action="append", default=None, help="W or W:T (repeatable; default 1 and 2).")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--data", type=Path, default=Path("runs/bench/track-workers-clips"))
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    cases = [parse_case(c) for c in (args.case or ["1", "2"])]
    data = clips(args.data, args.clips, args.frames, args.seed)
    names = sorted(p.name for p in data.iterdir() if (p / "seqinfo.ini").is_file())
    times: dict[int, list[float]] = {i: [] for i in range(len(cases))}
    reference: dict[int, dict[str, bytes]] = {}  # threads per worker -> the first run's files
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for i, (w, t) in enumerate(cases):
                out = Path(tmp) / f"case{i}"
                shutil.rmtree(out, ignore_errors=True)
                times[i].append(run_case(data, out, w, t))
                files = {n: (out / f"{n}.txt").read_bytes() for n in names}
                tpw = threads_per_worker(w, t)
                if reference.setdefault(tpw, files) != files:
                    sys.exit(f"workers {w} threads {t} round {r + 1}: results differ from the first run on {tpw} "
                             f"thread(s) per worker")  # fmt: skip
                print(f"round {r + 1} workers {w} threads {t if t is not None else 'default'} ({tpw} per worker): "
                      f"{times[i][-1]:.1f} s")  # fmt: skip
    keys = sorted(reference)
    across = {f"{a} vs {b} threads": rows_differing(reference[a], reference[b]) for a in keys for b in keys if a < b}
    total_rows = sum(len(v.splitlines()) for v in reference[keys[0]].values())
    frames = args.clips * args.frames
    base = statistics.median(times[0])
    rows = []
    for i, (w, t) in enumerate(cases):
        med = statistics.median(times[i])
        tpw = str(threads_per_worker(w, t)) + ("" if t else " (default)")
        rows.append({"workers": w, "threads": tpw, "seconds": med, "fps": frames / med, "speedup": base / med,
                     "runs": [round(x, 2) for x in times[i]]})  # fmt: skip
    cols = [
        Column("workers", width=8, fmt="d"),
        Column("threads", "threads/worker", 17, fmt=""),
        Column("seconds", "median s", 9, ".1f"),
        Column("fps", "frames/s", 9, ".2f"),
        Column("speedup", "speed-up", 9, ".2f"),
    ]
    print(f"sctmot track, {args.clips} SynthSwarm clips x {args.frames} frames (640x384), median of {args.rounds} "
          f"alternated runs, {os.cpu_count()} cores; files identical in every run on the same threads per "
          "worker")  # fmt: skip
    for k, v in across.items():
        print(f"{k} per worker: {v} of {total_rows} result rows differ (float rounding of the detector)")
    print(format_table(rows, cols))
    print(format_table(rows, cols, markdown=True))
    if args.json:
        doc = {"clips": args.clips, "frames": args.frames, "rounds": args.rounds, "cpu_count": os.cpu_count(),
               "machine": platform.machine(), "python": platform.python_version(), "rows": rows,
               "result_rows": total_rows, "rows_differing_across_threads": across}  # fmt: skip
        write_json(args.json, doc)


if __name__ == "__main__":
    main()
