"""Per-call cost of each predictor on the tracker's hot-path shape (B=1, N=50, T=8), as a ratio to
the Kalman filter measured in the same process (one torch thread).

Usage: python benchmarks/motion_predict_speed.py [N] [REPEATS]
"""

from __future__ import annotations

import sys
import time

import numpy as np
import torch

from sctmot.motion import build_predictor


def main(n: int = 50, repeats: int = 30) -> None:
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    pos = rng.random((1, n, 8, 2)) * 500
    mask = np.ones((1, n), bool)
    sizes = np.full((1, n, 8, 2), 12.0)
    cost = {}
    for name in ("cv", "kalman", "eqmotion", "smtp"):
        p = build_predictor(name)
        p.predict(pos, mask, (1280, 720), sizes=sizes)  # warm-up
        t = time.perf_counter()
        for _ in range(repeats):
            p.predict(pos, mask, (1280, 720), sizes=sizes)
        cost[name] = (time.perf_counter() - t) / repeats
    for name, c in cost.items():
        print(f"{name:<9} {c * 1e3:8.2f} ms/call  {c / cost['kalman']:6.2f} x kalman")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
