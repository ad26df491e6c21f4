"""How closely the ONNX export of a motion model forecasts what PyTorch does, on real swarm windows (#21's 1e-4 px).

For every sequence under each ``--data`` root, the forecast windows of ``sctmot forecast`` (T = the model's
history, P = its horizon, every agent of a frame's swarm together) are forecast three ways: PyTorch float32
(:class:`~sctmot.motion.learned.LearnedPredictor`), the onnxruntime export (:class:`~sctmot.export.runtime.
OnnxPredictor`, ``cached_export``) and the same model in float64 (the reference for both). Prints the largest and
the 99th-percentile absolute difference in pixels per root, and the swarm extent (largest spread of a window's last
positions) that rounding scales with.

Usage:
    python benchmarks/forecast_parity.py --data data/synthswarm/test --data ../shared/data/uavswarm/train \\
        [--split uavswarm-val] [--weights smtp] [--json runs/bench/forecast_parity.json]
"""

from __future__ import annotations

import argparse
import copy
import platform

import numpy as np


def float64_forecasts(pred, groups) -> list[np.ndarray]:
    """``groups`` forecast by a float64 copy of ``pred``'s model on unshifted normalised centres (the reference)."""
    import torch

    from sctmot.motion.windows import pad_groups

    model = copy.deepcopy(pred.model).double()
    out = []
    for g in groups:
        arr = pad_groups([g])
        pos = arr["positions"][:, :, -pred.history :]
        scale = np.asarray(g.image_size, np.float64)
        with torch.no_grad():
            f = model(torch.from_numpy(pos / scale), torch.from_numpy(arr["mask"])).numpy() * scale
        out.append(f[0, : len(g.ids)])
    return out


def main() -> None:
    from sctmot.eval.forecast import predict_groups
    from sctmot.export.runtime import OnnxPredictor, cached_export
    from sctmot.io.mot import discover_sequences
    from sctmot.io.report import Column, format_table, write_json
    from sctmot.io.splits import select_split
    from sctmot.motion.learned import LearnedPredictor
    from sctmot.motion.windows import extract_windows

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", action="append", required=True, help="Root of MOT sequences with gt (repeatable).")
    ap.add_argument("--split", default="all", help="Named split applied to every root (e.g. uavswarm-val).")
    ap.add_argument("--weights", default="smtp", help="Motion model weights (a path or bundled name).")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()

    torch_p = LearnedPredictor.from_weights(args.weights)
    onnx_p = OnnxPredictor(cached_export(args.weights))
    rows = []
    for root in args.data:
        groups = []
        for seq in select_split(discover_sequences(root), args.split):
            groups += extract_windows(seq.load_gt(), seq.info, torch_p.history, torch_p.horizon)
        a, b = predict_groups(torch_p, groups), predict_groups(onnx_p, groups)
        ref = float64_forecasts(torch_p, groups)
        d_ab = np.concatenate([np.abs(x - y).ravel() for x, y in zip(a, b, strict=True)])
        d_a = np.concatenate([np.abs(x - r).ravel() for x, r in zip(a, ref, strict=True)])
        d_b = np.concatenate([np.abs(y - r).ravel() for y, r in zip(b, ref, strict=True)])
        extent = max(float(np.ptp(g.positions[:, -1], 0).max()) for g in groups)
        rows.append({"data": root, "windows": int(sum(len(g.ids) for g in groups)), "extent_px": extent,
                     "onnx_vs_torch_max": float(d_ab.max()), "onnx_vs_torch_p99": float(np.quantile(d_ab, 0.99)),
                     "torch_vs_f64_max": float(d_a.max()), "onnx_vs_f64_max": float(d_b.max())})  # fmt: skip
    cols = [Column("data", width=36, fmt="", align="<"), Column("windows", fmt="d"), Column("extent_px", fmt=".0f")]
    cols += [Column(k, width=18, fmt=".1e") for k in rows[0] if k.endswith(("_max", "_p99"))]
    print(format_table(rows, cols))
    if args.json:
        write_json(args.json, {"weights": args.weights, "rows": rows, "machine": platform.machine()})


if __name__ == "__main__":
    main()
