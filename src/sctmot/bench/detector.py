"""Detector speed: frames/s at batch 1 and achieved GFLOP/s against a large matmul timed in the same run.

FLOPs are counted with ``torch.utils.flop_counter`` (a multiply-add counts 2); the matmul
reference is a square fp32 GEMM, the best this CPU does, so ``fraction`` says how close the
detector runs to the machine's limit.

Example:
    >>> import torch
    >>> from sctmot.models.detector.model import Detector, DetectorConfig
    >>> count_flops(Detector(DetectorConfig.preset("nano")).eval(), (64, 64)) > 0
    True
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.flop_counter import FlopCounterMode

from sctmot.bench.timer import median_time
from sctmot.config import comma_names
from sctmot.models.detector.model import Detector


@dataclass
class BenchResult:
    """Timings of one run (all on the same device and threads)."""

    fps: float
    ms_per_frame: float
    gflops_per_frame: float
    achieved_gflops: float
    matmul_gflops: float
    input_size: tuple[int, int]
    threads: int
    device: str

    @property
    def fraction(self) -> float:
        return self.achieved_gflops / self.matmul_gflops


def count_flops(model: Detector, input_size: tuple[int, int]) -> int:
    """FLOPs of one forward pass on a ``(W, H)`` input."""
    x = torch.zeros(1, 3, input_size[1], input_size[0], device=next(model.parameters()).device)
    with torch.inference_mode(), FlopCounterMode(display=False) as fc:
        model(x)
    return int(fc.get_total_flops())


def matmul_gflops(n: int = 2048, iters: int = 10, device: str = "cpu") -> float:
    """GFLOP/s of an ``n x n`` fp32 matmul (median of ``iters``)."""
    a = torch.randn(n, n, device=device)
    b = torch.randn(n, n, device=device)
    sync = torch.cuda.synchronize if device.startswith("cuda") else (lambda: None)
    return 2 * n**3 / median_time(lambda: a @ b, iters, warmup=2, sync=sync) / 1e9


def bench_detector(
    model: Detector,
    input_size: tuple[int, int] = (640, 384),
    iters: int = 30,
    warmup: int = 5,
    device: str = "cpu",
    fuse: bool = True,
    matmul_size: int = 2048,
    frames: Sequence[np.ndarray] | None = None,
) -> BenchResult:
    """Time the network forward pass plus post-processing on a random frame (batch 1).

    With ``frames`` (BGR images) the whole :meth:`Detector.detect` is timed on them in turn: letterbox, forward
    and NMS on real content. A random frame is the pessimistic case for NMS: on noise every anchor scores above
    the 0.01 threshold and reaches it, on swarm footage a few hundred do.
    """
    model = model.to(device).eval()
    flops = count_flops(model, input_size)
    if fuse:
        model.fuse_for_inference()
    x = torch.rand(1, 3, input_size[1], input_size[0], device=device) * 255
    if device == "cpu":
        x = x.contiguous(memory_format=torch.channels_last)
    sync = torch.cuda.synchronize if device.startswith("cuda") else (lambda: None)
    images = itertools.cycle(frames) if frames else None

    def step() -> object:
        return model.detect([next(images)]) if images else model.detect_batch(x)

    with torch.inference_mode():
        t = median_time(step, iters, warmup=warmup, sync=sync)
    ref = matmul_gflops(matmul_size, device=device)
    return BenchResult(1 / t, 1000 * t, flops / 1e9, flops / t / 1e9, ref, input_size, torch.get_num_threads(), device)


def sample_frames(root: str | Path, n: int) -> list[np.ndarray]:
    """``n`` evenly spaced frames of the MOT sequences under ``root`` (with images), read into memory."""
    from sctmot.io.frames import read_image
    from sctmot.io.mot import discover_sequences
    from sctmot.io.splits import with_images

    seqs = with_images(discover_sequences(root), "the detector is timed on frames")
    paths = [s.image_path(f) for s in seqs for f in range(1, s.info.seq_length + 1)]
    step = max(len(paths) // n, 1)
    return [read_image(p) for p in paths[::step][:n]]


def bench_models(
    presets: str = "nano,tiny",
    weights: str | None = None,
    input_size: tuple[int, int] | None = None,
    iters: int = 30,
    device: str = "cpu",
    matmul_size: int = 2048,
    data: str | None = None,
) -> tuple[list[dict[str, Any]], str]:
    """``sctmot bench detector``: time a weights file (or each comma-separated preset, random weights) with
    :func:`bench_detector`; returns the JSON rows and what the frames were.

    ``input_size`` defaults to the weights' own, or 640x384 for presets; ``data`` times real frames of a
    dataset root instead of a random frame.
    """
    from sctmot.models.detector.model import DetectorConfig
    from sctmot.models.detector.weights import load_detector

    if weights:
        models = {weights: load_detector(weights, input_size=input_size)}
    else:
        size = input_size or (640, 384)
        names = comma_names(presets, "--preset", "nano,tiny,s")
        models = {p: Detector(DetectorConfig.preset(p, input_size=size)) for p in names}
    frames = sample_frames(data, iters + 5) if data else None
    source = f"{len(frames)} frames of {data}" if frames else "a random frame"
    rows = []
    for name, model in models.items():
        size = tuple(model.cfg.input_size)
        r = bench_detector(model, size, iters=iters, device=device, matmul_size=matmul_size, frames=frames)
        rows.append(
            {
                "model": name,
                "input": list(size),
                "ms": r.ms_per_frame,
                "fps": r.fps,
                "gflop_per_frame": r.gflops_per_frame,
                "achieved_gflops": r.achieved_gflops,
                "matmul_gflops": r.matmul_gflops,
                "fraction": r.fraction,
                "threads": r.threads,
                "device": device,
                "frames": data or "random",
            }
        )
    return rows, source


def format_rows(rows: list[dict[str, Any]]) -> str:
    """The table of :func:`bench_models` rows."""
    from sctmot.io.report import Column, format_table

    cols = [
        Column("model", width=28, fmt="", align="<"),
        Column("input", width=10, fmt=lambda v: "x".join(map(str, v))),
        Column("ms", width=9, fmt=".1f"),
        Column("fps", width=8, fmt=".1f"),
        Column("gflop_per_frame", "GFLOP", 8),
        Column("achieved_gflops", "GFLOP/s", 9, ".1f"),
        Column("matmul_gflops", "matmul", 9, ".1f"),
        Column("fraction", "frac", 7),
    ]
    return format_table(rows, cols)
