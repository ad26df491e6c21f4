"""Box helpers shared by assignment, loss and post-processing.

Example:
    >>> import torch
    >>> cxcywh_to_xyxy(torch.tensor([[10., 10., 4., 2.]]))
    tensor([[ 8.,  9., 12., 11.]])
"""

from __future__ import annotations

import torch


def cxcywh_to_xyxy(b: torch.Tensor) -> torch.Tensor:
    """``(..., 4)`` centre/size -> corners."""
    half = b[..., 2:] / 2
    return torch.cat([b[..., :2] - half, b[..., :2] + half], -1)


def xyxy_to_cxcywh(b: torch.Tensor) -> torch.Tensor:
    """``(..., 4)`` corners -> centre/size."""
    return torch.cat([(b[..., :2] + b[..., 2:]) / 2, b[..., 2:] - b[..., :2]], -1)


def iou_cxcywh(a: torch.Tensor, b: torch.Tensor, pairwise: bool = False, eps: float = 1e-9) -> torch.Tensor:
    """IoU of centre/size boxes: elementwise ``(N,)`` or, with ``pairwise``, ``(N, M)``."""
    a, b = cxcywh_to_xyxy(a), cxcywh_to_xyxy(b)
    if pairwise:
        a, b = a[:, None], b[None]
    lt = torch.maximum(a[..., :2], b[..., :2])
    rb = torch.minimum(a[..., 2:], b[..., 2:])
    inter = (rb - lt).clamp(min=0).prod(-1)
    area_a = (a[..., 2:] - a[..., :2]).prod(-1)
    area_b = (b[..., 2:] - b[..., :2]).prod(-1)
    return inter / (area_a + area_b - inter + eps)
