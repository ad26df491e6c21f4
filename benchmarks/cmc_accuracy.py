"""Camera-motion estimates against the simulator's true camera motion, per SynthSwarm camera mode.

SynthSwarm knows each frame's camera (``CameraPath.background_affine``): the true frame-to-frame motion of the
background is ``A_t A_{t-1}^-1``. Each sequence's scene is drawn again from the seed, split and index its
``synthswarm.json`` records (the simulator is deterministic), and every CMC method's estimate is compared with the
truth where it matters, at the UAVs: the mean distance, over the ground-truth box centres of the previous frame,
between where the estimate and the truth send them (pixels). ``identity`` (no compensation) is the baseline: a
method helps only where its error is below the identity's. With ``--mask-gt`` each frame's ground-truth boxes are
kept out of the next estimate, as the tracker keeps its tracked boxes out (without it nothing is masked).

Usage:
    python benchmarks/cmc_accuracy.py --seqs data/synthswarm/val [--methods sparse,ecc] [--cmc-set KEY=VALUE] \\
        [--mask-gt] [--json F]
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from sctmot.config import parse_overrides, with_overrides
from sctmot.io.frames import MotSequenceSource
from sctmot.io.mot import discover_sequences
from sctmot.io.report import Column, format_table, write_json
from sctmot.sim.presets import load_preset, sequence_rng
from sctmot.sim.scene import make_scene
from sctmot.tracking.cmc import CameraMotion, CMCConfig


def true_motion(meta: dict, n_frames: int, preset: str | None = None) -> list[np.ndarray]:
    """The ``(2, 3)`` background motion from frame f-1 to f, f = 2..n, of the scene ``meta`` describes (drawn from
    ``preset``, default the bundled preset ``meta`` names)."""
    cfg = load_preset(preset or meta["preset"])
    seed, split, i = meta["seed"], meta["split"], meta["index"]
    rng = sequence_rng(seed, split, i)
    rng.integers(cfg.scene.frames[0], cfg.scene.frames[1] + 1)  # the length draw of simulate_dataset
    cam = make_scene(cfg.scene, rng, index=i, n_frames=n_frames).camera

    def full(f: int) -> np.ndarray:
        return np.vstack([cam.background_affine(f, 0.0, 0.0), [0.0, 0.0, 1.0]])

    return [(full(f) @ np.linalg.inv(full(f - 1)))[:2] for f in range(1, n_frames)]


def error(a: np.ndarray, b: np.ndarray, pts: np.ndarray) -> float:
    """Mean distance between where ``a`` and ``b`` send the points ``pts`` ``(N, 2)``."""
    return float(np.linalg.norm(pts @ a[:, :2].T + a[:, 2] - (pts @ b[:, :2].T + b[:, 2]), axis=1).mean())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seqs", required=True, help="Root of SynthSwarm sequences (with synthswarm.json).")
    ap.add_argument("--methods", default="sparse,ecc")
    ap.add_argument("--cmc-set", action="append", default=[], metavar="KEY=VALUE", help="CMCConfig overrides.")
    ap.add_argument("--preset", default=None, help="The YAML preset the sequences were simulated from, if not bundled.")
    ap.add_argument("--mask-gt", action="store_true", help="Keep the gt boxes out of the estimates (as tracks are).")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    fields = parse_overrides(args.cmc_set, "--cmc-set")
    errs: dict[tuple[str, str], list[float]] = defaultdict(list)
    for seq in discover_sequences(args.seqs):
        meta = json.loads((Path(seq.path) / "synthswarm.json").read_text())
        images = [img for _, img in MotSequenceSource(seq.path)]
        truth = true_motion(meta, len(images), args.preset)
        gt = seq.load_gt()
        centre = np.array([[seq.info.im_width / 2, seq.info.im_height / 2]])
        pts = [gt.at_frame(f).centers if len(gt.at_frame(f)) else centre for f in range(1, len(images))]
        for t, p in zip(truth, pts, strict=True):
            errs[(meta["camera"], "identity")].append(error(np.eye(2, 3), t, p))
        for m in [x for x in args.methods.split(",") if x]:
            cmc = CameraMotion(with_overrides(CMCConfig(m), fields))
            boxes = [gt.at_frame(f + 1).xyxy if args.mask_gt else None for f in range(len(images))]
            cmc.estimate(images[0], boxes[0])
            for img, b, t, p in zip(images[1:], boxes[1:], truth, pts, strict=True):
                errs[(meta["camera"], m)].append(error(cmc.estimate(img, b), t, p))
    rows = []
    for camera in sorted({c for c, _ in errs} | {"all"}):
        for m in ["identity", *[x for x in args.methods.split(",") if x]]:
            e = np.concatenate([errs[(c, m)] for c, mm in errs if mm == m and camera in (c, "all")])
            rows.append(
                {"camera": camera, "method": m, "mean": e.mean(), "p90": np.percentile(e, 90), "frames": len(e)}
            )
    cols = [
        Column("camera", width=8, fmt="", align="<"),
        Column("method", width=10, fmt="", align="<"),
        Column("mean", "mean px", 9, ".3f"),
        Column("p90", "p90 px", 9, ".3f"),
        Column("frames", width=8, fmt="d"),
    ]
    print(format_table(rows, cols))
    if args.json:
        write_json(args.json, {"rows": rows, "seqs": args.seqs, "cmc_set": fields, "mask_gt": args.mask_gt})


if __name__ == "__main__":
    main()
