"""Box geometry on NumPy arrays shared by the tracker, the detector's evaluation and the benchmarks.

Boxes are corner boxes ``x1, y1, x2, y2`` in pixels. (The detector's training-time box maths on
torch tensors, in centre form, lives in :mod:`sctmot.models.detector.boxes`.)

Example:
    >>> import numpy as np
    >>> a = np.array([[0.0, 0.0, 2.0, 2.0]])
    >>> b = np.array([[0.0, 0.0, 2.0, 2.0], [1.0, 0.0, 3.0, 2.0], [5.0, 5.0, 6.0, 6.0]])
    >>> np.round(iou_matrix(a, b), 3).tolist()
    [[1.0, 0.333, 0.0]]
"""

from __future__ import annotations

import numpy as np

__all__ = ["iou_matrix"]


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise IoU ``(K, N)`` of corner boxes ``a`` ``(K, 4)`` and ``b`` ``(N, 4)``; 0 for empty unions."""
    lt = np.maximum(a[:, None, :2], b[None, :, :2])  # (K, N, 2)
    rb = np.minimum(a[:, None, 2:], b[None, :, 2:])  # (K, N, 2)
    inter = np.clip(rb - lt, 0, None).prod(-1)  # (K, N)
    area_a = (a[:, 2:] - a[:, :2]).prod(-1)
    area_b = (b[:, 2:] - b[:, :2]).prod(-1)
    return inter / np.maximum(area_a[:, None] + area_b[None, :] - inter, 1e-12)
