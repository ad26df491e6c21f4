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
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch.utils.flop_counter import FlopCounterMode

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


def _timed(fn, warmup: int, iters: int, sync) -> float:
    for _ in range(warmup):
        fn()
    sync()
    times = []
    for _ in range(iters):
        t = time.perf_counter()
        fn()
        sync()
        times.append(time.perf_counter() - t)
    times.sort()
    return times[len(times) // 2]  # median: robust to other jobs on a shared machine


def matmul_gflops(n: int = 2048, iters: int = 10, device: str = "cpu") -> float:
    """GFLOP/s of an ``n x n`` fp32 matmul (median of ``iters``)."""
    a = torch.randn(n, n, device=device)
    b = torch.randn(n, n, device=device)
    sync = torch.cuda.synchronize if device.startswith("cuda") else (lambda: None)
    return 2 * n**3 / _timed(lambda: a @ b, 2, iters, sync) / 1e9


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
        t = _timed(step, warmup, iters, sync)
    ref = matmul_gflops(matmul_size, device=device)
    return BenchResult(1 / t, 1000 * t, flops / 1e9, flops / t / 1e9, ref, input_size, torch.get_num_threads(), device)
