"""Box geometry on NumPy arrays shared by the tracker, the detector's evaluation and the benchmarks.

Boxes are corner boxes ``x1, y1, x2, y2`` in pixels. (The detector's training-time box maths on
torch tensors, in centre form, lives in :mod:`sctmot.models.detector.boxes`.)

Example:
    >>> a = np.array([[0.0, 0.0, 2.0, 2.0]])
    >>> b = np.array([[0.0, 0.0, 2.0, 2.0], [1.0, 0.0, 3.0, 2.0], [5.0, 5.0, 6.0, 6.0]])
    >>> np.round(iou_matrix(a, b), 3).tolist()
    [[1.0, 0.333, 0.0]]
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["detached", "iou_matrix", "real_array"]


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise IoU ``(K, N)`` of corner boxes ``a`` ``(K, 4)`` and ``b`` ``(N, 4)``; 0 for empty unions."""
    lt = np.maximum(a[:, None, :2], b[None, :, :2])  # (K, N, 2)
    rb = np.minimum(a[:, None, 2:], b[None, :, 2:])  # (K, N, 2)
    inter = np.clip(rb - lt, 0, None).prod(-1)  # (K, N)
    area_a = (a[:, 2:] - a[:, :2]).prod(-1)
    area_b = (b[:, 2:] - b[:, :2]).prod(-1)
    return inter / np.maximum(area_a[:, None] + area_b[None, :] - inter, 1e-12)


def detached(x: Any) -> Any:
    """``x`` as NumPy can read it: a torch tensor (one that requires grad or lives on a GPU too) is detached and
    moved to the CPU; anything else is returned as is.

    Example:
        >>> import torch
        >>> np.asarray(detached(torch.ones(2, requires_grad=True))).tolist()
        [1.0, 1.0]
    """
    if callable(getattr(x, "detach", None)) and callable(getattr(x, "cpu", None)):
        return x.detach().cpu()
    return x


def real_array(x: Any) -> np.ndarray | None:
    """``x`` (a list, tuple, NumPy array or torch tensor, :func:`detached`) as a float64 array; ``None`` when it
    holds no real numbers (``None``, text, a mapping, complex values, ragged rows, objects): the caller names what
    it expected.

    Example:
        >>> real_array([[1, 2]]).tolist(), real_array("12"), real_array([[1], [2, 3]])
        ([[1.0, 2.0]], None, None)
    """
    x = detached(x)
    if x is None or isinstance(x, (str, bytes, dict)):
        return None
    try:
        return None if np.iscomplexobj(x) else np.asarray(x, np.float64)
    except (TypeError, ValueError):
        return None
