"""Constant-velocity Kalman filter over ``(cx, cy, w, h)`` (the SORT/ByteTrack motion model).

State ``x = (cx, cy, w, h, vcx, vcy, vw, vh)``, transition ``x' = F x`` with unit time step,
observation ``z = (cx, cy, w, h)``. Noise is proportional to the box size ``s = sqrt(w h)``
(ByteTrack uses the height; the geometric mean treats wide and tall boxes alike):

- initial covariance std: ``2 * std_position * s`` for positions/sizes, ``10 * std_velocity * s`` for velocities;
- process noise std per step: ``std_position * s`` and ``std_velocity * s``;
- measurement noise std: ``std_measurement * s``.

The filter runs over the T history boxes, then predicts P steps ahead. All agents of all
batches are filtered together with batched matrix products (no per-agent loop). Without
``sizes`` every box is taken as ``default_size`` of the image diagonal.

Example:
    >>> import numpy as np
    >>> pos = np.stack([np.arange(8.0), np.zeros(8)], -1)[None, None]  # (1, 1, 8, 2), 1 px/frame
    >>> kf = KalmanPredictor(horizon=2)
    >>> np.round(kf.predict(pos, np.ones((1, 1), bool), (640, 480)), 1).tolist()  # velocity starts at 0: lags
    [[[[7.8, 0.0], [8.7, 0.0]]]]
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from sctmot.motion.base import PREDICTORS, MotionPredictor, check_lengths


@dataclass
class KalmanConfig:
    """Noise settings (multiples of the box size ``sqrt(w h)``)."""

    std_position: float = 1.0 / 20
    std_velocity: float = 1.0 / 160
    std_measurement: float = 1.0 / 20
    default_size: float = 0.02


@PREDICTORS.register("kalman")
class KalmanPredictor(MotionPredictor):
    """Batched constant-velocity Kalman filter predictor.

    Args:
        history: nominal T (any T >= 1 works).
        horizon: P.
        config: noise settings, see :class:`KalmanConfig`.
    """

    def __init__(self, history: int = 8, horizon: int = 12, config: KalmanConfig | None = None) -> None:
        self.history, self.horizon = check_lengths("kalman", history, horizon)
        if config is not None and not isinstance(config, KalmanConfig):
            raise TypeError(f"kalman: config must be a KalmanConfig, got {type(config).__name__}")
        self.config = config or KalmanConfig()
        self._F = np.eye(8)
        self._F[:4, 4:] = np.eye(4)
        self._H = np.eye(4, 8)

    def _noise(self, s: np.ndarray, pos_w: float, vel_w: float) -> np.ndarray:
        """Diagonal covariances ``(M, 8, 8)`` from sizes ``s`` ``(M,)``."""
        std = np.concatenate([np.repeat((pos_w * s)[:, None], 4, 1), np.repeat((vel_w * s)[:, None], 4, 1)], 1)
        return np.einsum("mi,ij->mij", std**2, np.eye(8))

    def predict(self, positions, mask, image_size, embeddings=None, sizes=None) -> np.ndarray:
        pos = np.asarray(positions, dtype=np.float64)
        b, n, t, _ = pos.shape
        if sizes is None:
            diag = float(np.hypot(*image_size))
            wh = np.full((b, n, t, 2), self.config.default_size * diag)
        else:
            wh = np.asarray(sizes, dtype=np.float64)
        z = np.concatenate([pos, wh], -1).reshape(b * n, t, 4)  # (M, T, 4)
        s = np.sqrt(np.clip(z[:, 0, 2] * z[:, 0, 3], 1e-6, None))  # (M,)
        c = self.config
        F, H = self._F, self._H
        x = np.concatenate([z[:, 0], np.zeros_like(z[:, 0])], 1)  # (M, 8)
        cov = self._noise(s, 2 * c.std_position, 10 * c.std_velocity)
        Q = self._noise(s, c.std_position, c.std_velocity)
        R = np.einsum("m,ij->mij", (c.std_measurement * s) ** 2, np.eye(4))
        for k in range(1, t):  # loop over time only; all agents at once
            x = x @ F.T
            cov = F @ cov @ F.T + Q
            S = H @ cov @ H.T + R  # (M, 4, 4)
            K = np.linalg.solve(S, (cov @ H.T).transpose(0, 2, 1)).transpose(0, 2, 1)  # (M, 8, 4)
            x = x + np.einsum("mij,mj->mi", K, z[:, k] - x @ H.T)
            cov = cov - K @ H @ cov
        out = np.empty((b * n, self.horizon, 2))
        for k in range(self.horizon):
            x = x @ F.T
            out[:, k] = x[:, :2]
        out = out.reshape(b, n, self.horizon, 2)
        return np.where(np.asarray(mask, bool)[..., None, None], out, 0.0)


@functools.lru_cache(maxsize=16)
def kalman_weights(history: int, horizon: int) -> np.ndarray:
    """``(P, T)`` weights ``W`` with ``KF forecast_k = Σ_τ W[k, τ] c_τ`` for the default :class:`KalmanPredictor`.

    The filter is linear in the observations and, because all its covariances scale with the box size squared,
    its gains do not depend on the box size: its forecast of one coordinate is a fixed linear map of the T
    history values, read here from its response to unit impulses. Rows sum to 1 (a standing target stays put).
    The learned models' ``kalman`` anchor (:func:`~sctmot.motion.geometry.anchor_forecast`) is this map.

    Example:
        >>> np.round(kalman_weights(8, 12).sum(1), 6).tolist() == [1.0] * 12
        True
    """
    kf = KalmanPredictor(history=history, horizon=horizon)
    impulses = np.zeros((1, history, history, 2))  # (1, N=T impulses, T, 2)
    impulses[0, np.arange(history), np.arange(history), 0] = 1.0
    out = kf.predict(impulses, np.ones((1, history), bool), (1000, 1000))  # (1, T, P, 2)
    w = out[0, :, :, 0].T.copy()  # (P, T)
    w.setflags(write=False)  # shared by every caller of the cache
    return w
