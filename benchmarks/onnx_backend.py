"""PyTorch eager vs onnxruntime for each model the tracker runs per frame, on a quiet and on a busy machine.

For the bundled detector (one frame, letterbox and NMS included), SMTP (one swarm of 5 / 20 / 50 / 200 agents)
and the appearance branch (5 / 20 / 50 crops, cropping included): milliseconds per call with one intra-op thread
for both runtimes (the package's setting), alternating the two in each round, median over rounds; then the same
with ``--load`` busy-looping processes beside it (one: "another process uses the second core"). The exports are
the cached ones ``--backend onnxruntime`` uses; the parity columns are the largest output differences on the
timed inputs (detector: matched boxes, px; SMTP: forecasts, px at 1920x1080; appearance: 1 - cosine). The
``pipeline`` rows time the whole frame-by-frame job (detector, appearance, tracker with CMC; ms per frame, one
thread) on a simulated clip; their diff is 0 when both runtimes give the same tracks to 0.02 px.

Usage:
    python benchmarks/onnx_backend.py [--rounds 7] [--load 1] [--json runs/bench/onnx_backend.json]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import platform
from collections.abc import Callable

import numpy as np
import torch

from sctmot.bench.timer import median_time
from sctmot.export.runtime import OnnxAppearance, OnnxPredictor, cached_export
from sctmot.io.report import Column, format_table, write_json
from sctmot.models.threads import intra_op_threads


def _burn() -> None:
    x = 0
    while True:
        x = (x * 1103515245 + 12345) % 2**31


def _frame(seed: int = 0) -> np.ndarray:
    """The first frame of a simulated SynthSwarm clip."""
    import tempfile
    from pathlib import Path

    from sctmot.io.frames import MotSequenceSource
    from sctmot.sim import simulate_dataset

    seq = simulate_dataset(Path(tempfile.mkdtemp()), "synthswarm", seed=seed, sequences=1, frames=2)[0]
    return next(iter(MotSequenceSource(seq)))[1]


def cases() -> list[tuple[str, int, Callable[[], object], Callable[[], object], Callable[[], float]]]:
    """``(model, size, torch_call, onnx_call, parity)`` for every timed case."""
    from sctmot.detectors import OnnxDetector, SctmotDetector
    from sctmot.models.appearance import load_appearance
    from sctmot.motion.learned import LearnedPredictor

    image = _frame()
    out: list = []
    det_t, det_o = SctmotDetector(), OnnxDetector(cached_export("detector-nano-synthswarm"), threads=1)

    def det_parity() -> float:
        (a, _), (b, _) = det_t.detect(image), det_o.detect(image)
        return float(np.abs(a - b).max()) if len(a) == len(b) and len(a) else float("nan")

    out.append(("detector", 1, lambda: det_t.detect(image), lambda: det_o.detect(image), det_parity))
    smtp_t, smtp_o = LearnedPredictor.from_weights("smtp"), OnnxPredictor(cached_export("smtp"))
    rng = np.random.default_rng(0)
    for n in (5, 20, 50, 200):
        pos = np.cumsum(rng.normal(0, 3, (1, n, smtp_t.history, 2)), 2) + rng.uniform(100, 1800, (1, n, 1, 2))
        mask = np.ones((1, n), bool)

        def parity(pos=pos, mask=mask) -> float:
            return float(
                np.abs(smtp_t.predict(pos, mask, (1920, 1080)) - smtp_o.predict(pos, mask, (1920, 1080))).max()
            )

        out.append(("smtp", n, lambda p=pos, m=mask: smtp_t.predict(p, m, (1920, 1080)),
                    lambda p=pos, m=mask: smtp_o.predict(p, m, (1920, 1080)), parity))  # fmt: skip
    app_t, app_o = load_appearance("appearance-synthswarm"), OnnxAppearance(cached_export("appearance-synthswarm"))
    h, w = image.shape[:2]
    for n in (5, 20, 50):
        ctr = rng.uniform((20, 20), (w - 20, h - 20), (n, 2))
        boxes = np.c_[ctr - 8, ctr + 8]

        def app_parity(b=boxes) -> float:
            return float(1 - (app_t.embed(image, b) * app_o.embed(image, b)).sum(-1).min())

        out.append(("appearance", n, lambda b=boxes: app_t.embed(image, b), lambda b=boxes: app_o.embed(image, b),
                    app_parity))  # fmt: skip
    return out


def measure(rounds: int) -> list[dict]:
    rows = []
    for model, size, t_call, o_call, parity in cases():
        reps = 3 if model == "detector" else 20
        t_ms, o_ms = [], []
        with intra_op_threads(1):
            t_call(), o_call()  # warm-up
            for _ in range(rounds):  # alternate, so a burst of other work hits both
                t_ms.append(median_time(t_call, reps) * 1e3)
                o_ms.append(median_time(o_call, reps) * 1e3)
            diff = parity()
        t, o = float(np.median(t_ms)), float(np.median(o_ms))
        rows.append({"model": model, "size": size, "torch_ms": t, "onnx_ms": o, "speedup": t / o, "max_diff": diff})
    return rows


def pipeline_rows(frames: int, rounds: int) -> list[dict]:
    """Frames per second of the whole pipeline (detector, appearance, tracker, CMC) on one simulated clip, torch
    vs onnxruntime, alternating; the tracks of the two must agree (checked: same boxes to 0.02 px)."""
    import tempfile
    import time
    from pathlib import Path

    from sctmot.io.frames import MotSequenceSource
    from sctmot.pipeline import Pipeline, PipelineConfig
    from sctmot.sim import simulate_dataset

    seq = simulate_dataset(Path(tempfile.mkdtemp()), "synthswarm", seed=11, sequences=1, frames=frames)[0]
    pipes = {b: Pipeline(PipelineConfig(backend=b, threads=1)) for b in ("torch", "onnxruntime")}
    times: dict[str, list[float]] = {b: [] for b in pipes}
    tracks: dict[str, list[np.ndarray]] = {}
    for _ in range(rounds):
        for b, pipe in pipes.items():
            t = time.perf_counter()
            tracks[b] = [out.tracks for out in pipe.run(MotSequenceSource(seq))]
            times[b].append(time.perf_counter() - t)
    same = all(a.shape == b.shape and np.allclose(a, b, atol=0.02) for a, b in zip(*tracks.values(), strict=True))
    t, o = (float(np.median(times[b])) for b in pipes)
    return [{"model": "pipeline", "size": frames, "torch_ms": t / frames * 1e3, "onnx_ms": o / frames * 1e3,
             "speedup": t / o, "max_diff": 0.0 if same else float("nan")}]  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--load", type=int, default=1, help="Busy-looping processes in the loaded phase.")
    ap.add_argument("--pipeline-frames", type=int, default=100, help="Clip length of the pipeline rows (0: none).")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    cols = [Column("phase", width=7, fmt="", align="<"), Column("model", width=11, fmt="", align="<"),
            Column("size", width=5, fmt="d"), Column("torch_ms", "torch ms", 9, ".2f"),
            Column("onnx_ms", "ort ms", 8, ".2f"), Column("speedup", "ratio", 6, ".2f"),
            Column("max_diff", "max diff", 9, ".1e")]  # fmt: skip
    rows = []
    for phase in ("quiet", "loaded"):
        procs = [mp.Process(target=_burn, daemon=True) for _ in range(args.load if phase == "loaded" else 0)]
        for p in procs:
            p.start()
        try:
            rows += [{"phase": phase, **r} for r in measure(args.rounds)]
            if args.pipeline_frames:
                rows += [{"phase": phase, **r} for r in pipeline_rows(args.pipeline_frames, 3)]
        finally:
            for p in procs:
                p.terminate()
    print(format_table(rows, cols))
    if args.json:
        meta = {"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
                "torch": torch.__version__, "threads": 1, "load": args.load, "rounds": args.rounds}  # fmt: skip
        write_json(args.json, {"meta": meta, "rows": rows})


if __name__ == "__main__":
    main()
