"""Small synthetic gt for the foundation tests (io, eval, perturb)."""

from __future__ import annotations

import numpy as np

from sctmot.io import MotTable


def linear_tracks(n_tracks: int, n_frames: int, size: float = 20.0, spacing: float = 60.0) -> MotTable:
    """``n_tracks`` well separated boxes moving right 2 px/frame over frames ``1..n_frames`` (gt rows)."""
    f, i = np.meshgrid(np.arange(1, n_frames + 1), np.arange(1, n_tracks + 1), indexing="ij")
    f, i = f.ravel(), i.ravel()
    boxes = np.stack([10 + 2.0 * (f - 1), 10 + spacing * (i - 1), np.full(f.size, size), np.full(f.size, size)], 1)
    return MotTable.from_arrays(f, i, boxes)
