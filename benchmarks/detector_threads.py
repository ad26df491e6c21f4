"""The detector's thread policy on a quiet and on a busy machine: torch with 1 or 2 intra-op threads, OpenMP's
default (spinning) or passive waiting, onnxruntime with 1 or 2 threads, spinning or not, and sctmot's default
(what ``sctmot track`` runs: ``--backend auto`` with the ``sctmot.threads`` policy).

Each setting runs in its own subprocess (``OMP_WAIT_POLICY`` is read once, when OpenMP starts), detects the same
SynthSwarm frame ``--frames`` times after a warm-up (median ms); settings alternate, ``--rounds`` times
each (the lower median is kept), first quiet, then with ``--load`` busy-looping processes beside them (one:
another job on the second core).

Usage:
    python benchmarks/detector_threads.py [--frames 15] [--load 1] [--json runs/bench/detector_threads.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys

#: setting -> (backend, threads, environment, onnxruntime spinning). "torch 2 threads" (OpenMP spinning) is torch
#: eager as it ran before the policy; the last row is whatever the pipeline's defaults build, as the CLI runs it.
UNSET, PASSIVE = {"OMP_WAIT_POLICY": None}, {"OMP_WAIT_POLICY": "PASSIVE"}  # unset: OpenMP's default (spins)
SETTINGS = {
    "torch 1 thread": ("torch", 1, UNSET, False),
    "torch 2 threads": ("torch", 2, UNSET, False),
    "torch 2 threads, OMP passive": ("torch", 2, PASSIVE, False),
    "onnxruntime 1 thread": ("onnxruntime", 1, UNSET, False),
    "onnxruntime 2 threads, spinning": ("onnxruntime", 2, UNSET, True),
    "onnxruntime 2 threads": ("onnxruntime", 2, UNSET, False),
    "sctmot default": ("default", 0, PASSIVE, False),
}
BASELINE = "torch 2 threads"


def worker(setting: str, frames: int) -> None:
    """Time one setting (run in a fresh interpreter) and print ``{"ms": ...}``."""
    import tempfile
    from pathlib import Path

    import torch

    from sctmot.bench.timer import median_time
    from sctmot.detectors import OnnxDetector, SctmotDetector
    from sctmot.export.runtime import cached_export
    from sctmot.io.frames import MotSequenceSource
    from sctmot.sim import simulate_dataset

    backend, threads, _, spin = SETTINGS[setting]
    seq = simulate_dataset(Path(tempfile.mkdtemp()), "synthswarm", seed=0, sequences=1, frames=2)[0]
    image = next(iter(MotSequenceSource(seq)))[1]
    if backend == "torch":
        torch.set_num_threads(threads)
        det = SctmotDetector()
    elif backend == "default":
        from sctmot.pipeline import Pipeline, PipelineConfig

        det = Pipeline(PipelineConfig(appearance=None)).detector
    else:
        det = OnnxDetector(cached_export("detector-nano-synthswarm"), threads=threads)
        if spin:  # onnxruntime's own default, which sctmot.threads turns off
            import onnxruntime as ort

            opts = ort.SessionOptions()
            opts.intra_op_num_threads = threads
            det.session = ort.InferenceSession(str(det.path), opts, providers=["CPUExecutionProvider"])
    print(
        json.dumps(
            {"ms": median_time(lambda: det.detect(image), frames, warmup=3) * 1e3, "detector": type(det).__name__}
        )
    )


def run(setting: str, frames: int) -> dict:
    env = {k: v for k, v in {**os.environ, **SETTINGS[setting][2]}.items() if v is not None}
    out = subprocess.run([sys.executable, __file__, "--worker", setting, "--frames", str(frames)], env=env,
                         capture_output=True, text=True, check=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=15)
    ap.add_argument("--load", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--json", default=None)
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        return worker(args.worker, args.frames)
    from sctmot.bench.timer import busy_load
    from sctmot.export.runtime import cached_export
    from sctmot.io.report import Column, format_table, write_json

    cached_export("detector-nano-synthswarm")  # exported once, before any timing
    rows = []
    for phase in ("quiet", "loaded"):
        with busy_load(args.load if phase == "loaded" else 0):
            times: dict[str, list[float]] = {s: [] for s in SETTINGS}
            kind: dict[str, str] = {}
            for _ in range(args.rounds):
                for s in SETTINGS:
                    out = run(s, args.frames)
                    times[s].append(out["ms"])
                    kind[s] = out["detector"]
        rows += [{"phase": phase, "setting": s, "detector": kind[s], "ms": min(t), "runs": t} for s, t in times.items()]
    base = {r["phase"]: r["ms"] for r in rows if r["setting"] == BASELINE}
    quiet = {r["setting"]: r["ms"] for r in rows if r["phase"] == "quiet"}
    for r in rows:
        r["speedup"] = base[r["phase"]] / r["ms"]
        r["vs_quiet"] = r["ms"] / quiet[r["setting"]]
    cols = [Column("phase", width=7, fmt="", align="<"), Column("setting", width=32, fmt="", align="<"),
            Column("ms", "ms/frame", 9, ".1f"), Column("speedup", f"speed vs {BASELINE}", 24, ".2f"),
            Column("vs_quiet", "time vs quiet", 14, ".2f")]  # fmt: skip
    print(format_table(rows, cols))
    if args.json:
        meta = {"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(), "load": args.load,
                "frames": args.frames, "rounds": args.rounds}  # fmt: skip
        write_json(args.json, {"meta": meta, "rows": rows})


if __name__ == "__main__":
    main()
