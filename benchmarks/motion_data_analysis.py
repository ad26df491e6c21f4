"""What limits forecasting on UAVSwarm: oracle velocity, shared error, per-sequence deceleration, frame repeats.

Prints, for the forecast windows (T = 8, P = 12) of every sequence of a MOT gt root:

- ADE of ``cv`` and of the "oracle velocity" forecast ``c_{t-1} + k v*`` with ``v*`` the least-squares
  velocity of the true future (the part of cv's error that is not velocity change);
- the Kalman filter's ADE and what is left of it when the error shared by the swarm is removed: in every
  window group with at least two scored UAVs the group's mean error vector at each step is subtracted (an
  oracle that knows the common future motion, i.e. the camera's or the whole swarm's change of course);
- the median displacement at step P along the mean history velocity relative to cv's (1 = keeps going,
  < 1 = slows down or turns), for windows faster than 0.5 px/frame;
- the fraction of frames where every UAV holds still and the gaps between them (a 25/24 -> 30 fps
  conversion gives gaps of exactly 5 or 6).

Usage: python benchmarks/motion_data_analysis.py [GT_ROOT] [--json OUT]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from sctmot.eval.forecast import predict_groups, window_errors
from sctmot.io import discover_sequences
from sctmot.io.splits import UAVSWARM_VAL
from sctmot.motion import build_predictor
from sctmot.motion.windows import dense_tracks, extract_windows, pad_groups


def analyse(seq, history: int = 8, horizon: int = 12) -> dict:
    groups = extract_windows(seq.load_gt(), seq.info, history, horizon)
    out: dict = {"sequence": seq.name, "held_out": seq.name in UAVSWARM_VAL, "windows": 0}
    tracks, _ = dense_tracks(seq.load_gt(), seq.info.seq_length)
    step = np.linalg.norm(tracks[1:, :, :2] - tracks[:-1, :, :2], axis=-1)  # (F-1, K), NaN where unobserved
    seen = ~np.isnan(step)
    n_seen = seen.sum(1)
    still = (np.where(seen, step, 1.0) == 0).sum(1)
    frozen = np.nonzero((n_seen > 0) & (still == n_seen))[0]
    gaps = np.diff(frozen)
    out["frozen_frames"] = float(len(frozen) / max((n_seen > 0).sum(), 1))
    out["frozen_gap_mode"] = int(np.bincount(gaps).argmax()) if len(gaps) else None
    if not groups:
        return out
    arr = pad_groups(groups)
    tm = arr["target_mask"]
    pos, tgt = arr["positions"][tm], arr["target"][tm]  # (W, T, 2), (W, P, 2)
    last = pos[:, -1]
    k = np.arange(1, horizon + 1)[None, :, None]
    v = (pos[:, -1] - pos[:, 0]) / (history - 1)
    cv = last[:, None] + k * v[:, None]
    d = tgt - last[:, None]
    v_star = (d * k).sum(1) / (k**2).sum()
    oracle = last[:, None] + k * v_star[:, None]
    speed = np.linalg.norm(v, axis=-1)
    fast = speed > 0.5
    ratio = (d[:, -1] * v).sum(-1) / np.maximum(speed**2, 1e-9) / horizon
    kf = build_predictor("kalman", history=history, horizon=horizon)
    err, _, own, _ = window_errors(groups, predict_groups(kf, groups))  # (W, P); own NaN in 1-UAV groups
    multi = ~np.isnan(own).any(1)
    if multi.any():
        out.update(
            shared_windows=int(multi.sum()),
            kalman_ade_px=float(err[multi].mean()),
            kalman_own_ade_px=float(own[multi].mean()),
        )
    out.update(
        windows=int(len(pos)),
        cv_ade_px=float(np.linalg.norm(cv - tgt, axis=-1).mean()),
        oracle_velocity_ade_px=float(np.linalg.norm(oracle - tgt, axis=-1).mean()),
        speed_px=float(speed.mean()),
        along_velocity_ratio=float(np.median(ratio[fast])) if fast.any() else None,
    )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("gt_root", nargs="?", default="../shared/data/uavswarm/train")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    rows = [analyse(s) for s in discover_sequences(args.gt_root)]
    print(
        "| sequence | held out | windows | speed px/frame | cv ADE | oracle-velocity ADE | Kalman ADE (>= 2 UAVs) "
        "| Kalman ADE less shared error | along-v ratio @P | frozen frames | gap |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    fmt = lambda x, f: "—" if x is None else format(x, f)  # noqa: E731
    for r in rows:
        print(
            f"| {r['sequence']} | {'yes' if r['held_out'] else ''} | {r['windows']} | {fmt(r.get('speed_px'), '.2f')} "
            f"| {fmt(r.get('cv_ade_px'), '.2f')} | {fmt(r.get('oracle_velocity_ade_px'), '.2f')} "
            f"| {fmt(r.get('kalman_ade_px'), '.2f')} | {fmt(r.get('kalman_own_ade_px'), '.2f')} "
            f"| {fmt(r.get('along_velocity_ratio'), '.2f')} | {r['frozen_frames']:.2f} "
            f"| {fmt(r['frozen_gap_mode'], 'd')} |"
        )
    for name, sel in (("held-out", True), ("training", False)):
        part = [r for r in rows if r["held_out"] == sel and r["windows"]]
        w = np.array([r["windows"] for r in part])
        if len(part):
            cv = np.average([r["cv_ade_px"] for r in part], weights=w)
            orc = np.average([r["oracle_velocity_ade_px"] for r in part], weights=w)
            sh = [r for r in part if "kalman_ade_px" in r]
            ws = np.array([r["shared_windows"] for r in sh])
            kf = np.average([r["kalman_ade_px"] for r in sh], weights=ws)
            own = np.average([r["kalman_own_ade_px"] for r in sh], weights=ws)
            print(
                f"{name}: {len(part)} sequences, {w.sum()} windows, cv ADE {cv:.3f}, oracle-velocity ADE {orc:.3f}; "
                f"{ws.sum()} windows in swarms of >= 2: Kalman ADE {kf:.3f}, less the shared error {own:.3f}"
            )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
