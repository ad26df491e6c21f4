"""Swarm geometry shared by the learned motion models (SMTP, EqMotion) and their training.

All functions work on torch tensors of normalised box centres in the layout of
:class:`~sctmot.motion.base.MotionPredictor`: ``(B, N, T, 2)`` positions, ``(B, N)`` masks of real agents.

Example:
    >>> import torch
    >>> pos = torch.tensor([[[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]]])  # (1, 1, 3, 2)
    >>> anchor_forecast(pos, 2, "cv").tolist()
    [[[[3.0, 0.0], [4.0, 0.0]]]]
    >>> first_differences(pos)[0, 0].tolist()
    [[0.0, 0.0], [1.0, 0.0], [1.0, 0.0]]
"""

from __future__ import annotations

import functools

import numpy as np
import torch
from torch import nn

from sctmot.motion.kalman import kalman_weights

__all__ = ["Forecaster", "anchor_displacement", "anchor_forecast", "first_differences", "mean_velocity", "swarm_mean"]


def swarm_mean(x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Paper Eq. 1: frame-wise mean over the real agents; ``(B, N, T, n)`` -> ``(B, 1, T, n)``."""
    w = mask.to(x.dtype)[:, :, None, None]  # (B, N, 1, 1)
    return (x * w).sum(1, keepdim=True) / w.sum(1, keepdim=True).clamp(min=1.0)


def first_differences(pos: torch.Tensor) -> torch.Tensor:
    """``v_t = c_t - c_{t-1}`` along the time axis, with ``v`` at the first step = 0; shape kept."""
    return torch.cat([torch.zeros_like(pos[:, :, :1]), pos[:, :, 1:] - pos[:, :, :-1]], 2)


def mean_velocity(pos: torch.Tensor) -> torch.Tensor:
    """``v̄ = (c_{t-1} - c_{t-T}) / (T - 1)`` per agent: ``(B, N, T, 2)`` -> ``(B, N, 2)``."""
    return (pos[:, :, -1] - pos[:, :, 0]) / max(pos.shape[2] - 1, 1)


@functools.lru_cache(maxsize=16)
def _kalman_anchor(history: int, horizon: int) -> np.ndarray:
    # numpy, not a tensor: a tensor cached while torch.export traces would be a fake one
    w = np.asarray(kalman_weights(history, horizon), np.float64)  # (P, T)
    w.flags.writeable = False
    return w


def anchor_forecast(pos: torch.Tensor, horizon: int, anchor: str) -> torch.Tensor:
    """The forecast a model's displacement output is added to: ``(B, N, T, 2)`` -> ``(B, N, P, 2)``.

    ``last``: the last observed position repeated; ``cv``: the mean-velocity extrapolation
    ``c_{t-1} + k (c_{t-1} - c_{t-T}) / (T - 1)``; ``kalman``: the Kalman filter's forecast
    (:func:`~sctmot.motion.kalman.kalman_weights`). The last position plus :func:`anchor_displacement`.
    """
    return pos[:, :, -1:, :] + anchor_displacement(pos, horizon, anchor)


def anchor_displacement(pos: torch.Tensor, horizon: int, anchor: str) -> torch.Tensor:
    """:func:`anchor_forecast` minus the last observed position, from differences of positions only.

    Its float32 rounding is relative to the motion (pixels), not to the image: summed over absolute positions, a
    normalised coordinate near 1 rounds to 1.1e-4 px at 1920 px, and two runtimes summing in different orders
    disagree by that much. ``kalman`` uses that its weights sum to 1 over the history:
    ``Σ_t w_pt c_t = c_{t-1} + Σ_t w_pt (c_t - c_{t-1})``.
    """
    if anchor == "last":
        return torch.zeros_like(pos[:, :, -1:, :]).expand(-1, -1, horizon, -1)
    if anchor == "cv":
        v = mean_velocity(pos)  # (B, N, 2)
        steps = torch.arange(1, horizon + 1, dtype=pos.dtype, device=pos.device)[:, None]
        return steps * v[:, :, None]
    if anchor == "kalman":
        w = torch.tensor(_kalman_anchor(pos.shape[2], horizon), dtype=pos.dtype, device=pos.device)  # (P, T)
        return torch.einsum("pt,bntc->bnpc", w, pos - pos[:, :, -1:, :])
    raise ValueError(f"unknown anchor {anchor!r}; use 'cv', 'kalman' or 'last'")


class Forecaster(nn.Module):
    """A learned motion model whose forecast is the last observed position plus :meth:`displacement`.

    ``forward(positions (B, N, T, 2), mask (B, N), embeddings | None) -> (B, N, P, 2)`` normalised centres, as
    training uses it. :class:`~sctmot.motion.learned.LearnedPredictor` and the ONNX export call
    :meth:`displacement` instead and add the last position in float64 pixels, so the float32 model never rounds
    a coordinate the size of the image. A model that is :attr:`translation_equivariant` (its forecast moves
    with a shift of every input) is also fed positions relative to the swarm, for the same reason.
    """

    translation_equivariant: bool = True
    #: Whether the ONNX export may run the exporter's graph optimiser. It rewrites ``x + 1e-12`` as ``x``; a model
    #: whose results depend on such a constant exports without it (a larger, slower graph: SMTP's is 1.2-1.6x
    #: slower unoptimised, and SMTP has no such constant).
    export_optimised: bool = True

    def displacement(
        self, positions: torch.Tensor, mask: torch.Tensor, embeddings: torch.Tensor | None = None
    ) -> torch.Tensor:
        """The forecast minus each agent's last observed position: ``(B, N, T, 2)`` -> ``(B, N, P, 2)``."""
        raise NotImplementedError

    def forward(
        self, positions: torch.Tensor, mask: torch.Tensor, embeddings: torch.Tensor | None = None
    ) -> torch.Tensor:
        last = positions[:, :, -1:] * mask.to(positions.dtype)[:, :, None, None]  # (B, N, 1, 2)
        return last + self.displacement(positions, mask, embeddings)
