"""Synthetic scenes for the tracking tests: straight-line UAVs as gt tables and per-frame detections."""

from __future__ import annotations

import numpy as np

from sctmot.io import MotTable


def linear_scene(
    starts: list[tuple[float, float]],
    velocities: list[tuple[float, float]],
    frames: int,
    size: float = 12.0,
) -> MotTable:
    """Gt of UAVs ``i`` at ``starts[i] + t * velocities[i]`` (box centres), ids from 1, frames 1..frames."""
    rows_f, rows_i, rows_b = [], [], []
    for i, ((x0, y0), (vx, vy)) in enumerate(zip(starts, velocities, strict=True), 1):
        t = np.arange(frames, dtype=np.float64)
        cx, cy = x0 + vx * t, y0 + vy * t
        rows_f.append(t + 1)
        rows_i.append(np.full(frames, i))
        rows_b.append(np.stack([cx - size / 2, cy - size / 2, np.full(frames, size), np.full(frames, size)], 1))
    return MotTable.from_arrays(np.concatenate(rows_f), np.concatenate(rows_i), np.concatenate(rows_b))


def gt_frames(gt: MotTable, seq_length: int, score: float = 1.0) -> list[np.ndarray]:
    """Perfect detections: per-frame ``(N, 5)`` ``[x1, y1, x2, y2, score]`` from a gt table."""
    out = []
    for f in range(1, seq_length + 1):
        rows = gt.at_frame(f)
        out.append(np.concatenate([rows.xyxy, np.full((len(rows), 1), score)], 1))
    return out


def run(tracker, frames: list[np.ndarray]) -> list[np.ndarray]:
    """``tracker.update`` on every frame; the list of outputs."""
    return [tracker.update(d) for d in frames]


def ids_of_truth(outputs: list[np.ndarray], gt: MotTable, gt_id: int, max_dist: float = 3.0) -> list[int]:
    """Output id covering gt ``gt_id``'s centre in each frame where it is reported (centre within max_dist)."""
    ids = []
    for f, out in enumerate(outputs, 1):
        rows = gt.at_frame(f)
        rows = rows.select(rows.ids == gt_id)
        if len(rows) == 0 or len(out) == 0:
            continue
        c = rows.centers[0]
        oc = (out[:, :2] + out[:, 2:4]) / 2
        d = np.linalg.norm(oc - c, axis=1)
        if d.min() <= max_dist:
            ids.append(int(out[d.argmin(), 4]))
    return ids
