"""Memory and kill-safety of a long ``sctmot track`` run: resident memory over 20 k frames x 50 UAVs.

Writes one synthetic MOT sequence (no images: ``--frames`` frames of ``--uavs`` UAVs flying smooth curves with
detector-like jitter, 3 % misses and scores in [0.3, 1]), runs ``sctmot track SEQ --detections public`` in a
subprocess and samples its resident memory (``/proc/PID/status`` VmRSS) and the last frame in its result file
every 0.2 s. Reports the memory when frame 2,000 is written, the peak after it and their ratio (target <= 1.1:
results are streamed to disk, nothing grows with the run's length). With ``--kill-after S`` the run is killed
(SIGKILL) after S seconds instead, and the result file is read back: it must parse, and its last frame must be
within one second of tracking of the last frame seen written before the kill.

Usage:
    python benchmarks/track_memory.py [--frames 20000] [--uavs 50] [--kill-after S] [--json F]
"""

from __future__ import annotations

import argparse
import os
import platform
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from sctmot.io.mot import MotTable, SeqInfo, read_results, write_det, write_seqinfo
from sctmot.io.report import write_json


def synthetic_sequence(root: Path, frames: int, uavs: int, seed: int = 0) -> Path:
    """A gt-free MOT sequence whose ``det/det.txt`` holds ``uavs`` smooth tracks over ``frames`` frames."""
    rng = np.random.default_rng(seed)
    w, h = 1920, 1080
    t = np.arange(1, frames + 1)[:, None]  # (F, 1)
    ctr0 = rng.uniform((200, 150), (w - 200, h - 150), (uavs, 2))
    amp, period, phase = (
        rng.uniform(50, 150, (uavs, 2)),
        rng.uniform(200, 600, (uavs, 2)),
        rng.uniform(0, 6.3, (uavs, 2)),
    )
    cx = ctr0[:, 0] + amp[:, 0] * np.sin(2 * np.pi * t / period[:, 0] + phase[:, 0])  # (F, U)
    cy = ctr0[:, 1] + amp[:, 1] * np.sin(2 * np.pi * t / period[:, 1] + phase[:, 1])
    size = rng.uniform(10, 30, uavs)
    keep = rng.random((frames, uavs)) > 0.03
    f_idx, u_idx = np.nonzero(keep)
    jitter = rng.normal(0, 0.8, (len(f_idx), 2))
    x = cx[f_idx, u_idx] + jitter[:, 0] - size[u_idx] / 2
    y = cy[f_idx, u_idx] + jitter[:, 1] - size[u_idx] / 2
    boxes = np.c_[x, y, size[u_idx], size[u_idx]]
    seq = root / "Long-001"
    write_seqinfo(SeqInfo("Long-001", frames, w, h), seq / "seqinfo.ini")
    dets = MotTable.from_arrays(f_idx + 1, -np.ones(len(f_idx)), boxes, score=rng.uniform(0.3, 1.0, len(f_idx)))
    write_det(dets, seq / "det" / "det.txt")
    return seq


def _rss_mb(pid: int) -> float | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except (FileNotFoundError, ProcessLookupError):
        return None
    return None


def _last_frame(path: Path) -> int:
    """The frame of the last complete line of a result file (0 when none)."""
    if not path.is_file():
        return 0
    with path.open("rb") as fh:
        fh.seek(0, os.SEEK_END)
        fh.seek(max(fh.tell() - 4096, 0))
        lines = fh.read().split(b"\n")[:-1]  # the text after the last newline may be partial
    return int(lines[-1].split(b",")[0]) if lines else 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--uavs", type=int, default=50)
    ap.add_argument("--warmup-frame", type=int, default=2000)
    ap.add_argument("--kill-after", type=float, default=None)
    ap.add_argument("--predictor", default="smtp")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    root = Path(tempfile.mkdtemp())
    seq = synthetic_sequence(root, args.frames, args.uavs)
    out = root / "out"
    cmd = [sys.executable, "-m", "sctmot", "track", str(seq), "--detections", "public", "--out", str(out),
           "--predictor", args.predictor, "--no-appearance"]  # fmt: skip
    result = out / "Long-001.txt"
    start = time.perf_counter()
    log = (root / "track.log").open("w")  # a file, not a pipe: an unread pipe fills and blocks the run
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=log)
    samples: list[tuple[float, int, float]] = []  # (seconds, last frame written, RSS MB)
    while proc.poll() is None:
        rss = _rss_mb(proc.pid)
        if rss is not None:
            samples.append((time.perf_counter() - start, _last_frame(result), rss))
        if args.kill_after is not None and time.perf_counter() - start >= args.kill_after:
            proc.send_signal(signal.SIGKILL)
            proc.wait()
            break
        time.sleep(0.2)
    wall = time.perf_counter() - start
    doc: dict = {"frames": args.frames, "uavs": args.uavs, "predictor": args.predictor, "wall_s": wall,
                 "machine": platform.processor() or platform.machine(), "cpus": os.cpu_count()}  # fmt: skip
    if args.kill_after is None:
        if proc.returncode != 0:
            sys.exit(f"track failed ({proc.returncode}): {(root / 'track.log').read_text()[-2000:]}")
        at = next((rss for _, f, rss in samples if f >= args.warmup_frame), None)
        after = [rss for _, f, rss in samples if f >= args.warmup_frame]
        doc |= {"rss_at_warmup_mb": at, "peak_after_mb": max(after) if after else None,
                "peak_mb": max(r for *_, r in samples), "fps": args.frames / wall}  # fmt: skip
        doc["ratio"] = doc["peak_after_mb"] / at if at else None
        print(f"{args.frames} frames x {args.uavs} UAVs in {wall:.0f} s ({doc['fps']:.1f} frames/s): RSS "
              f"{at:.0f} MB at frame {args.warmup_frame}, peak after {doc['peak_after_mb']:.0f} MB "
              f"(ratio {doc['ratio']:.3f}); peak overall {doc['peak_mb']:.0f} MB")  # fmt: skip
    else:
        table = read_results(result)  # must parse: every flushed line is complete
        last = int(table.frame.max()) if len(table) else 0
        seen = [(t, f) for t, f, _ in samples if t <= wall - 1.0]  # written at least 1 s before the kill
        before = max((f for _, f in seen), default=0)
        doc |= {"killed_after_s": args.kill_after, "last_frame_in_file": last, "last_frame_1s_before": before}
        print(f"killed after {wall:.1f} s: the result file parses, last frame {last}; {before} had been written "
              f"1 s before the kill (lost <= 1 s: {last >= before})")  # fmt: skip
    if args.json:
        write_json(args.json, doc)


if __name__ == "__main__":
    main()
