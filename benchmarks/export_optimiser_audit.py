"""Does the exporter's graph optimiser change what the detector and appearance exports compute? (#21 audit)

``torch.onnx.export(dynamo=True)`` runs onnxscript's optimiser, which rewrote EqMotion's ``x + 1e-12`` as ``x``
(a dropped constant: BENCHMARKS.md, "Forecast parity"); motion models can opt out of it
(``Forecaster.export_optimised``), the detector and the appearance branch still use it. This exports each bundled
model twice, with and without the optimiser, and runs both graphs through onnxruntime on a real SynthSwarm frame and
on the inputs where a dropped guard constant would show: black, white and flat-grey images and crops (a zero
feature norm). PyTorch's output on the same crops is the third column for the appearance branch.

Usage:
    python benchmarks/export_optimiser_audit.py [--frame data/synthswarm/test/SynthSwarm-test-001/img1/000001.jpg]
        [--json runs/bench/export_optimiser_audit.json]
"""

from __future__ import annotations

import argparse
import functools
import platform
import tempfile
from pathlib import Path
from unittest import mock

import numpy as np


def export_both(name: str, weights: str, out: Path) -> dict[bool, Path]:
    """``sctmot.export.onnx.<name>(weights)`` written with and without the exporter's optimiser."""
    from sctmot.export import onnx as ex

    paths = {}
    for opt in (True, False):
        with mock.patch.object(ex, "_write", functools.partial(ex._write, optimize=opt)):
            paths[opt] = getattr(ex, name)(weights, out / f"{name}-{'opt' if opt else 'raw'}.onnx")
    return paths


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frame", default=None, help="A real frame for the detector (default: none, edge inputs only).")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()

    import cv2
    import torch

    from sctmot.export.runtime import onnx_session
    from sctmot.io.report import Column, format_table, write_json
    from sctmot.models.appearance import load_appearance
    from sctmot.models.detector import load_detector

    torch.set_num_threads(1)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        app = export_both("export_appearance", "appearance-synthswarm", Path(tmp))
        model = load_appearance("appearance-synthswarm", fuse=True)
        k = model.config.crop
        crops = {"random": np.random.default_rng(0).random((4, 3, k, k), np.float32),
                 "black": np.zeros((2, 3, k, k), np.float32), "white": np.ones((2, 3, k, k), np.float32),
                 "flat grey": np.full((2, 3, k, k), 0.5, np.float32)}  # fmt: skip
        sessions = {o: onnx_session(p)[0] for o, p in app.items()}
        for case, x in crops.items():
            a, b = (sessions[o].run(None, {"crops": x})[0] for o in (True, False))
            with torch.no_grad():
                t = model(torch.from_numpy(x)).numpy()
            rows.append({"model": "appearance", "input": case, "opt_vs_raw": float(np.abs(a - b).max()),
                         "opt_vs_torch": float(np.abs(a - t).max()), "finite": bool(np.isfinite(a).all())})  # fmt: skip

        det = export_both("export_detector", "detector-nano-synthswarm", Path(tmp))
        w, h = load_detector("detector-nano-synthswarm").cfg.input_size
        images = {"black": np.zeros((1, 3, h, w), np.float32), "white": np.full((1, 3, h, w), 255, np.float32),
                  "grey 114 (padding)": np.full((1, 3, h, w), 114, np.float32)}  # fmt: skip
        if args.frame:
            im = cv2.imread(args.frame, cv2.IMREAD_COLOR)
            if im is None:
                raise SystemExit(f"error: {args.frame}: cannot read image")
            im = cv2.resize(im, (w, h))[..., ::-1].transpose(2, 0, 1)
            images["frame"] = np.ascontiguousarray(im)[None].astype(np.float32)
        sessions = {o: onnx_session(p)[0] for o, p in det.items()}
        for case, x in images.items():
            a, b = (sessions[o].run(None, {"images": x})[0] for o in (True, False))
            rows.append({"model": "detector", "input": case, "opt_vs_raw": float(np.abs(a - b).max()),
                         "opt_vs_torch": None, "finite": bool(np.isfinite(a).all())})  # fmt: skip
    cols = [Column("model", width=11, fmt="", align="<"), Column("input", width=19, fmt="", align="<"),
            Column("opt_vs_raw", "optimised vs not", 17, ".2e"),
            Column("opt_vs_torch", "optimised vs torch", 19, ".2e"), Column("finite", width=7, fmt="")]  # fmt: skip
    print(format_table(rows, cols))
    if args.json:
        write_json(args.json, {"meta": {"machine": platform.processor() or platform.machine(), "frame": args.frame},
                               "rows": rows})  # fmt: skip


if __name__ == "__main__":
    main()
