"""Forecast error with the camera's motion taken out: ADE/FDE of each predictor on SynthSwarm ground-truth
windows, in image coordinates and in camera-compensated coordinates.

Compensated: every frame's camera motion is estimated from the frames (``sctmot.tracking.cmc``, the pipeline's
default) and each window's history and target are mapped into the pixels of its last history frame ``t - 1``, so
the forecast is of the UAVs' own motion (what the tracker's predictor sees once it compensates; it applies each
new frame's motion itself before matching). The two errors are in pixels of comparable frames; a predictor whose
compensated error is much lower spends most of its raw error on the camera.

Usage:
    python benchmarks/forecast_compensated.py --seqs data/synthswarm/test [--predictors cv,kalman,smtp] [--json F]
"""

from __future__ import annotations

import argparse

import numpy as np

from sctmot.eval.forecast import ForecastStats, predict_groups, window_errors
from sctmot.io.frames import MotSequenceSource
from sctmot.io.mot import discover_sequences
from sctmot.io.report import Column, format_table, write_json
from sctmot.motion import build_predictor
from sctmot.motion.windows import WindowGroup, extract_windows
from sctmot.tracking.cmc import CameraMotion, CMCConfig


def camera_chain(images: list[np.ndarray]) -> list[np.ndarray]:
    """``M[f]`` ``(3, 3)``: frame ``f``'s pixels (0-based) -> frame 0's, from the estimated frame-to-frame motion."""
    cmc = CameraMotion(CMCConfig("sparse"))
    chain = [np.eye(3)]
    cmc.estimate(images[0])
    for img in images[1:]:
        a = np.vstack([cmc.estimate(img), [0.0, 0.0, 1.0]])  # f-1 -> f
        chain.append(chain[-1] @ np.linalg.inv(a))
    return chain


def _map(m: np.ndarray, pts: np.ndarray) -> np.ndarray:
    return pts @ m[:2, :2].T + m[:2, 2]


def compensated(g: WindowGroup, chain: list[np.ndarray]) -> WindowGroup:
    """``g`` with history and target in the pixels of its last history frame (0-based ``g.frame - 2``)."""
    t, p = g.positions.shape[1], g.target.shape[1]
    ref = np.linalg.inv(chain[g.frame - 2])  # frame 0 -> frame t-1
    hist = np.stack([_map(ref @ chain[g.frame - 1 - t + k], g.positions[:, k]) for k in range(t)], 1)
    tgt = np.stack([_map(ref @ chain[g.frame - 1 + k], g.target[:, k]) for k in range(p)], 1)
    return WindowGroup(g.frame, g.ids, hist, g.sizes, tgt, g.target_mask, g.image_size)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seqs", required=True)
    ap.add_argument("--predictors", default="cv,kalman,smtp")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    names = [n for n in args.predictors.split(",") if n]
    preds = {n: build_predictor(n) for n in names}
    errs: dict[tuple[str, str], list[np.ndarray]] = {(n, k): [] for n in names for k in ("image", "compensated")}
    for seq in discover_sequences(args.seqs):
        images = [img for _, img in MotSequenceSource(seq.path)]
        groups = extract_windows(seq.load_gt(), seq.info, 8, 12)
        if not groups:
            continue
        chain = camera_chain(images)
        comp = [compensated(g, chain) for g in groups]
        for n, pred in preds.items():
            errs[(n, "image")].append(window_errors(groups, predict_groups(pred, groups))[0])
            errs[(n, "compensated")].append(window_errors(comp, predict_groups(pred, comp))[0])
    rows = []
    for n in names:
        for k in ("image", "compensated"):
            e = np.concatenate(errs[(n, k)])
            s = ForecastStats.from_errors(e, e)
            rows.append({"predictor": n, "coordinates": k, "ADE": s.ade_px, "FDE": s.fde_px, "windows": s.windows})
    cols = [
        Column("predictor", width=10, fmt="", align="<"),
        Column("coordinates", width=13, fmt="", align="<"),
        Column("ADE", "ADE px", 9, ".3f"),
        Column("FDE", "FDE px", 9, ".3f"),
        Column("windows", width=9, fmt="d"),
    ]
    print(format_table(rows, cols))
    if args.json:
        write_json(args.json, {"rows": rows, "seqs": args.seqs})


if __name__ == "__main__":
    main()
