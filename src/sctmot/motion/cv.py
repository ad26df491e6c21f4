"""Constant-velocity baselines: mean displacement over the history (``cv``) or the last one (``cv-last``).

``cv``:      ``c_{t-1+k} = c_{t-1} + k * (c_{t-1} - c_{t-T}) / (T - 1)``, k = 1..P
``cv-last``: ``c_{t-1+k} = c_{t-1} + k * (c_{t-1} - c_{t-2})``

Example:
    >>> import numpy as np
    >>> pos = np.array([[[[0.0, 0.0], [1.0, 0.0], [4.0, 0.0]]]])  # (1, 1, 3, 2)
    >>> m = np.ones((1, 1), bool)
    >>> ConstantVelocity(horizon=1).predict(pos, m, (10, 10)).tolist()
    [[[[6.0, 0.0]]]]
    >>> ConstantVelocity(horizon=1, last_only=True).predict(pos, m, (10, 10)).tolist()
    [[[[7.0, 0.0]]]]
"""

from __future__ import annotations

import numpy as np

from sctmot.motion.base import PREDICTORS, MotionPredictor, check_lengths


class ConstantVelocity(MotionPredictor):
    """Linear extrapolation of the last observed centre (works for any T >= 2).

    Args:
        history: nominal T (only used by callers that build windows; any T >= 2 is accepted).
        horizon: P, number of future frames.
        last_only: use the last displacement instead of the mean over the window.
    """

    def __init__(self, history: int = 8, horizon: int = 12, last_only: bool = False) -> None:
        self.history, self.horizon = check_lengths("cv", history, horizon)
        self.last_only = last_only

    def velocity(self, positions: np.ndarray) -> np.ndarray:
        """Per-frame velocity ``(B, N, 2)`` estimated from ``(B, N, T, 2)`` positions."""
        pos = np.asarray(positions, dtype=np.float64)
        if pos.shape[-2] < 2:
            return np.zeros(pos.shape[:-2] + (2,))
        if self.last_only:
            return pos[..., -1, :] - pos[..., -2, :]
        return (pos[..., -1, :] - pos[..., 0, :]) / (pos.shape[-2] - 1)

    def predict(self, positions, mask, image_size, embeddings=None, sizes=None) -> np.ndarray:
        pos = np.asarray(positions, dtype=np.float64)
        steps = np.arange(1, self.horizon + 1, dtype=np.float64)[:, None]  # (P, 1)
        out = pos[..., -1:, :] + steps * self.velocity(pos)[..., None, :]  # (B, N, P, 2)
        return np.where(np.asarray(mask, bool)[..., None, None], out, 0.0)


@PREDICTORS.register("cv")
def _cv(history: int = 8, horizon: int = 12) -> ConstantVelocity:
    return ConstantVelocity(history, horizon)


@PREDICTORS.register("cv-last")
def _cv_last(history: int = 8, horizon: int = 12) -> ConstantVelocity:
    return ConstantVelocity(history, horizon, last_only=True)
