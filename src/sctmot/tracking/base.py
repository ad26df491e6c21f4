"""The tracker contract and the registry every tracker (SCT-MOT and the baselines) is built from.

A tracker takes one frame's detections and returns its tracks::

    update(dets (N, 5|6) [x1, y1, x2, y2, score(, cls)], embeddings (N, d) | None, frame | None)
        -> (M, 6) [x1, y1, x2, y2, track_id, score], ids from 1
    reset()  forget every track (ids restart at 1)

Registered classes (:data:`TRACKERS`) also carry what a benchmark needs to build and tune them without knowing
which tracker they are:

- ``search_space``: the tuning grid of their main thresholds (``{parameter: [values]}``, the product is searched);
- ``from_params(image_size, params, config=None)``: a tracker for a sequence of ``image_size`` with ``params``
  overriding ``config`` (sctmot: dotted :class:`~sctmot.tracking.TrackerConfig` fields; baselines: their own
  constructor keywords);
- ``motion_swappable``: True when a ``predictor`` parameter swaps its motion model (``sctmot+kalman``).

Example:
    >>> import numpy as np
    >>> trk = TRACKERS.get("sctmot").from_params((640, 480), {"predictor": "cv"})
    >>> isinstance(trk, Tracker), trk.update(np.array([[10.0, 10, 20, 20, 0.9]]))[:, 4].tolist()
    (True, [1.0])
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from sctmot.errors import SctmotError
from sctmot.registry import Registry

__all__ = ["MAX_FRAME", "TRACKERS", "Tracker", "frame_number"]

#: The largest frame number a tracker or the pipeline takes: what a MOT file may hold (:mod:`sctmot.io.mot` reads
#: frames up to 2^31 - 1), so every result can be written and read back.
MAX_FRAME = 2**31 - 1


@runtime_checkable
class Tracker(Protocol):
    """What every tracker offers (see the module docstring for the array layouts)."""

    def update(
        self, dets: np.ndarray | None, embeddings: np.ndarray | None = None, frame: int | None = None
    ) -> np.ndarray: ...

    def reset(self) -> None: ...


#: Every tracker by name: ``sctmot`` (:mod:`sctmot.tracking.tracker`) and the baselines
#: (:mod:`sctmot.tracking.baselines`: boxmot and roboflow ``trackers``, imported only when built).
TRACKERS: Registry = Registry("tracker", plugins=("sctmot.tracking.tracker", "sctmot.tracking.baselines"))


def frame_number(frame: Any) -> int:
    """A frame number handed to a tracker or the pipeline (an int, or text or a float that is one, from 1 to
    :data:`MAX_FRAME`), else one :class:`~sctmot.errors.SctmotError` (``2.7`` is not frame 2, NaN and infinity are
    none).

    Example:
        >>> frame_number("12"), frame_number(3.0)
        (12, 3)
    """
    try:
        n = int(frame)
        whole = n == float(frame)
    except (TypeError, ValueError, OverflowError):
        raise SctmotError(f"frame number {frame!r}: expected a whole number") from None
    if not 1 <= n <= MAX_FRAME or not whole:
        raise SctmotError(f"frame number {frame!r}: expected a whole number from 1 to {MAX_FRAME}")
    return n
