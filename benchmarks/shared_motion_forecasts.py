"""Can the motion a swarm shares be foretold from its 8-frame history? Analytic tries on UAVSwarm.

Most of every predictor's forecast error on UAVSwarm is shared by the whole swarm (``sctmot forecast``'s
"shared" column): the camera's or the swarm's change of course. Every forecast here is the Kalman filter's
forecast of each UAV's offset from the swarm mean (Eq. 1) plus a forecast of the swarm mean itself, so only the
shared part changes between rows:

- ``kalman``: the Kalman filter on the swarm mean too (by linearity, exactly the plain Kalman filter);
- ``kalman-last-m``: the Kalman filter on the swarm mean's last m frames only (a fresher common velocity);
- ``quadratic-a``: the swarm mean's least-squares position, velocity and acceleration at the last frame,
  extrapolated with the acceleration damped by ``a``;
- ``recentre``: ``kalman`` plus a correction linear in the swarm's offset from the image centre (a camera that
  keeps the swarm in view), one slope per step and axis fitted by median regression on the training sequences.

Prints ADE (px) on the training and the held-out (``uavswarm-val``) sequences and writes the JSON.

Usage: python benchmarks/shared_motion_forecasts.py [GT_ROOT] [--json OUT]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from sctmot.io import discover_sequences
from sctmot.io.splits import select_split
from sctmot.motion.kalman import kalman_weights
from sctmot.motion.windows import extract_windows

T, P = 8, 12


def swarm_mean_forecasts(mean: np.ndarray) -> dict[str, np.ndarray]:
    """``(T, 2)`` swarm-mean history -> ``(P, 2)`` forecasts of the swarm mean, by variant name."""
    out = {"kalman": kalman_weights(T, P) @ mean}
    for m in range(3, T):
        out[f"kalman-last-{m}"] = kalman_weights(m, P) @ mean[-m:]
    tau = np.arange(T) - (T - 1.0)
    coef = np.linalg.lstsq(np.stack([np.ones(T), tau, tau**2 / 2], 1), mean, rcond=None)[0]  # (3, 2)
    k = np.arange(1, P + 1.0)[:, None]
    for a in (0.25, 0.5, 1.0):
        out[f"quadratic-{a}"] = coef[0] + k * coef[1] + a * k**2 / 2 * coef[2]
    return out


def collect(seqs) -> list[dict]:
    """Per scored window: its target, the Kalman forecast of its offset from the swarm mean, the swarm-mean
    forecasts and the swarm's offset from the image centre (in image sizes)."""
    kw = kalman_weights(T, P)  # (P, T)
    rows = []
    for s in seqs:
        for g in extract_windows(s.load_gt(), s.info, T, P):
            if not g.target_mask.any():
                continue
            mean = g.positions.mean(0)  # (T, 2)
            rel = np.einsum("pt,ntc->npc", kw, g.positions - mean)[g.target_mask]  # (n, P, 2)
            wh = np.asarray(g.image_size, float)
            rows.append(
                {
                    "target": g.target[g.target_mask],
                    "rel": rel,
                    "mean": swarm_mean_forecasts(mean),
                    "offset": (mean[-1] - wh / 2) / wh,
                    "wh": wh,
                }
            )
    return rows


def median_slope(x: np.ndarray, y: np.ndarray, iters: int = 30) -> float:
    """Slope of the least-absolute-deviation line ``y ~ b x + c`` (iteratively reweighted least squares), so the
    few recordings where cv misses by tens of pixels do not set it."""
    w = np.ones_like(y)
    for _ in range(iters):
        a = np.stack([x, np.ones_like(x)], 1) * np.sqrt(w)[:, None]
        b, c = np.linalg.lstsq(a, y * np.sqrt(w), rcond=None)[0]
        w = 1.0 / np.maximum(np.abs(y - b * x - c), 1e-5)
    return float(b)


def recentre_slopes(rows: list[dict]) -> np.ndarray:
    """``(P, 2)`` median-regression slopes of the swarm-mean error (in image sizes) on the centre offset."""
    x = np.stack([r["offset"] for r in rows])  # (G, 2)
    y = np.stack([(r["target"] - r["rel"] - r["mean"]["kalman"]).mean(0) / r["wh"] for r in rows])  # (G, P, 2)
    return np.array([[median_slope(x[:, a], y[:, k, a]) for a in (0, 1)] for k in range(P)])


def ade(rows: list[dict], slopes: np.ndarray) -> dict[str, float]:
    errs: dict[str, list[np.ndarray]] = {}
    for r in rows:
        forecasts = dict(r["mean"])
        forecasts["recentre"] = r["mean"]["kalman"] + slopes * r["offset"] * r["wh"]
        for name, m in forecasts.items():
            errs.setdefault(name, []).append(np.linalg.norm(r["rel"] + m - r["target"], axis=-1).mean(-1))
    return {k: float(np.concatenate(v).mean()) for k, v in errs.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("gt_root", nargs="?", default="../shared/data/uavswarm/train")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    seqs = discover_sequences(args.gt_root)
    train, held = collect(select_split(seqs, "uavswarm-train")), collect(select_split(seqs, "uavswarm-val"))
    slopes = recentre_slopes(train)
    res = {"training": ade(train, slopes), "held-out": ade(held, slopes)}
    print("| swarm-mean forecast | training ADE px | held-out ADE px |")
    print("|---|---:|---:|")
    for name in res["training"]:
        print(f"| {name} | {res['training'][name]:.3f} | {res['held-out'][name]:.3f} |")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({**res, "recentre_slopes": slopes.tolist()}, fh, indent=1)


if __name__ == "__main__":
    main()
