"""The motion-predictor interface and registry shared by forecasting and the tracker.

A predictor maps swarm windows to future positions. Inputs are in **pixels**; a predictor that
works in normalised coordinates (SMTP, EqMotion: centres divided by image width/height, DESIGN §2)
normalises inside ``predict``.

Shapes::

    positions  (B, N, T, 2)  box centres cx, cy over the T history frames (oldest first)
    mask       (B, N)        True for real agents, False for padding
    sizes      (B, N, T, 2)  optional box w, h (used by the Kalman filter)
    embeddings (B, N, T, d)  optional appearance embeddings (SMTP's E; zeros when absent)
    ->         (B, N, P, 2)  predicted centres for the next P frames

Registered names (see :data:`PREDICTORS`): ``cv``, ``cv-last``, ``kalman``, ``eqmotion``, ``smtp``.

Example:
    >>> import numpy as np
    >>> from sctmot.motion import build_predictor
    >>> p = build_predictor("cv", horizon=2)
    >>> pos = np.array([[[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]]])  # (1, 1, 3, 2)
    >>> p.predict(pos, np.ones((1, 1), bool), (100, 100)).tolist()
    [[[[3.0, 0.0], [4.0, 0.0]]]]
"""

from __future__ import annotations

import numbers
from abc import ABC, abstractmethod

import numpy as np

from sctmot.errors import SctmotError
from sctmot.registry import Registry


def check_lengths(name: str, history: object, horizon: object) -> tuple[int, int]:
    """``(history, horizon)`` of predictor ``name`` when both are whole numbers >= 1, else one
    :class:`~sctmot.errors.SctmotError` (``horizon=0`` gave empty forecasts, NaN failed at the first predict)."""
    for what, v in (("history", history), ("horizon", horizon)):
        if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < 1:
            raise SctmotError(f"motion predictor {name!r}: {what} = {v!r} must be a whole number >= 1")
    return int(history), int(horizon)  # type: ignore[call-overload]


class MotionPredictor(ABC):
    """Base class: ``predict`` future centres from a window of past centres.

    Attributes:
        history: T, the number of past frames the predictor expects (learned predictors need
            exactly T; analytic ones accept any T >= 2).
        horizon: P, the number of future frames returned.
    """

    history: int = 8
    horizon: int = 12
    #: True when ``predict`` needs exactly ``history`` frames (learned models); callers with longer
    #: windows then pass the last ``history`` frames.
    fixed_history: bool = False
    #: True when the predictor reads appearance ``embeddings`` (SMTP trained with E); trackers then pass them.
    uses_embeddings: bool = False

    @abstractmethod
    def predict(
        self,
        positions: np.ndarray,
        mask: np.ndarray,
        image_size: tuple[int, int],
        embeddings: np.ndarray | None = None,
        sizes: np.ndarray | None = None,
    ) -> np.ndarray:
        """Predict ``(B, N, P, 2)`` future centres in pixels.

        Args:
            positions: ``(B, N, T, 2)`` past centres in pixels.
            mask: ``(B, N)`` bool, True for real agents.
            image_size: ``(width, height)`` in pixels.
            embeddings: optional ``(B, N, T, d)`` appearance embeddings.
            sizes: optional ``(B, N, T, 2)`` box sizes in pixels.
        """


#: Every predictor by name; the analytic ones and the learned models register from their own modules.
PREDICTORS: Registry = Registry(
    "motion predictor", plugins=("sctmot.motion.cv", "sctmot.motion.kalman", "sctmot.motion.learned")
)


def build_predictor(name: str, **kwargs: object) -> MotionPredictor:
    """Instantiate a registered predictor, e.g. ``build_predictor("smtp", weights=path)``.

    Unknown keyword arguments are an error naming them (``build_predictor("kalman", horizn=3)``).
    """
    return PREDICTORS.build(name, **kwargs)
