"""Tiny synthetic MOT sequences for the detector tests (drawn with cv2; no simulator needed)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from sctmot.io.mot import MotTable, SeqInfo, write_gt, write_seqinfo


def render_sequence(
    root: Path,
    name: str,
    frames: int = 8,
    size: tuple[int, int] = (192, 128),
    n: int = 4,
    seed: int = 0,
    box_range: tuple[float, float] = (4.0, 14.0),
) -> Path:
    """Write ``root/name`` with ``img1/*.jpg`` (textured sky, dark quadcopter blobs) and ``gt/gt.txt``."""
    rng = np.random.default_rng(seed)
    w, h = size
    seq = root / name
    (seq / "img1").mkdir(parents=True, exist_ok=True)
    (seq / "gt").mkdir(exist_ok=True)
    pos = rng.uniform([16, 16], [w - 16, h - 16], (n, 2))
    vel = rng.uniform(-2, 2, (n, 2))
    sz = rng.uniform(*box_range, n)
    rows = []
    yy = np.linspace(0, 1, h)[:, None, None]
    for f in range(1, frames + 1):
        sky = (np.array([200, 170, 140]) * (1 - 0.3 * yy) + rng.normal(0, 6, (h, w, 3))).clip(0, 255)
        img = np.ascontiguousarray(np.broadcast_to(sky, (h, w, 3)).astype(np.uint8))
        pos = np.clip(pos + vel, 10, [w - 10, h - 10])
        for i in range(n):
            cx, cy = pos[i]
            s = sz[i]
            bw, bh = s, s * 0.6
            colour = tuple(int(c) for c in rng.integers(20, 70, 3))
            cv2.ellipse(img, (int(cx), int(cy)), (max(int(bw / 4), 1), max(int(bh / 3), 1)), 0, 0, 360, colour, -1)
            for dx in (-bw / 2, bw / 2):
                cv2.line(img, (int(cx), int(cy)), (int(cx + dx), int(cy - bh / 2)), colour, 1)
            rows.append((f, i + 1, cx - bw / 2, cy - bh / 2, bw, bh))
        cv2.imwrite(str(seq / "img1" / f"{f:06d}.jpg"), img)
    a = np.asarray(rows, dtype=np.float64)
    write_gt(MotTable.from_arrays(a[:, 0], a[:, 1], a[:, 2:6]), seq / "gt" / "gt.txt")
    write_seqinfo(SeqInfo(name=name, seq_length=frames, im_width=w, im_height=h), seq / "seqinfo.ini")
    return seq


def render_dataset(root: Path, seqs: int = 2, **kw) -> Path:
    """Several sequences under ``root`` (one seed each)."""
    for s in range(seqs):
        render_sequence(root, f"syn-{s:02d}", seed=s, **kw)
    return root
