"""Adapters that give third-party trackers the :class:`~sctmot.tracking.SCTTracker` interface.

Only the benchmark imports this module, and each adapter imports its library when it is built:
boxmot is AGPL-3.0 and an optional extra (``pip install sctmot[baselines]``), never a dependency
of the tracker itself.

- boxmot 25.0.0: ``bytetrack``, ``ocsort``, ``hybridsort``, ``botsort``, ``deepocsort``, all with
  appearance embeddings and camera-motion compensation off (no ReID weights are loaded, nothing
  is downloaded). boxmot wants an image on its first update (it normalises some association
  modes by the frame size); a blank image of the sequence's size is passed.
- roboflow ``trackers`` (Apache-2.0): ``rf-sort``, ``rf-bytetrack``, ``rf-ocsort``.

Every adapter takes ``update(dets (N, 5|6) [x1, y1, x2, y2, score(, cls)]) -> (M, 6)
[x1, y1, x2, y2, id, score]`` with ids from 1, like :class:`~sctmot.tracking.SCTTracker`.

Example (needs boxmot):
    >>> import numpy as np
    >>> trk = build_baseline("bytetrack", image_size=(640, 480))  # doctest: +SKIP
    >>> trk.update(np.array([[10, 10, 30, 30, 0.9]])).shape  # doctest: +SKIP
    (0, 6)
"""

from __future__ import annotations

import importlib
import logging
from collections.abc import Callable
from typing import Any

import numpy as np

from sctmot.errors import SctmotError

#: boxmot class name and the keyword arguments that switch off ReID and camera-motion compensation.
BOXMOT: dict[str, tuple[str, dict[str, Any]]] = {
    "bytetrack": ("ByteTrack", {}),
    "ocsort": ("OcSort", {}),
    "hybridsort": ("HybridSort", {"use_embeddings": False, "cmc_method": None}),
    "botsort": ("BotSort", {"use_embeddings": False, "use_cmc": False}),
    "deepocsort": ("DeepOcSort", {"use_embeddings": False, "cmc_off": True}),
}

#: roboflow ``trackers`` class names.
ROBOFLOW: dict[str, str] = {"rf-sort": "SORTTracker", "rf-bytetrack": "ByteTrackTracker", "rf-ocsort": "OCSORTTracker"}


def baseline_names() -> list[str]:
    """Every baseline name :func:`build_baseline` knows."""
    return list(BOXMOT) + list(ROBOFLOW)


def _import(module: str) -> Any:
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise SctmotError(
            f"baseline trackers need {module!r} ({exc}); install them with: pip install 'sctmot[baselines]'"
        ) from None


class BoxmotTracker:
    """A boxmot 25.0.0 tracker behind the sctmot interface.

    Args:
        name: a key of :data:`BOXMOT`.
        image_size: ``(width, height)`` of the sequence (for the blank frame boxmot wants).
        params: overrides of the tracker's own defaults (e.g. ``track_thresh``).
    """

    def __init__(self, name: str, image_size: tuple[int, int], **params: Any) -> None:
        boxmot = _import("boxmot")
        cls_name, fixed = BOXMOT[name]
        cls = getattr(boxmot, cls_name)  # boxmot imports lazily; importing re-configures its logger
        self._make: Callable[[], Any] = lambda: cls(**{**fixed, **params})
        self._image = np.zeros((int(image_size[1]), int(image_size[0]), 3), np.uint8)
        self.reset()

    def reset(self) -> None:
        logging.getLogger("boxmot").setLevel(logging.WARNING)  # boxmot logs every tracker's settings at INFO
        self._tracker = self._make()

    def update(self, dets: np.ndarray, embeddings: np.ndarray | None = None, frame: int | None = None) -> np.ndarray:
        d = np.zeros((len(dets), 6))
        d[:, :5] = np.asarray(dets, np.float64)[:, :5]  # class 0 for every UAV
        out = self._tracker.update(d, self._image)  # (M, 8) x1, y1, x2, y2, id, conf, cls, det_ind
        if len(out) == 0:
            return np.zeros((0, 6))
        res = np.asarray(out[:, :6], np.float64)
        res[:, 4] += 1  # boxmot ids start at 0
        return res


class RoboflowTracker:
    """A roboflow ``trackers`` tracker behind the sctmot interface (unconfirmed tracks are not output).

    Args:
        name: a key of :data:`ROBOFLOW`.
        image_size: unused (kept for a uniform constructor).
        params: overrides of the tracker's own defaults.
    """

    def __init__(self, name: str, image_size: tuple[int, int], **params: Any) -> None:
        trackers = _import("trackers")
        self._sv = _import("supervision")
        self._make: Callable[[], Any] = lambda: getattr(trackers, ROBOFLOW[name])(**params)
        self.reset()

    def reset(self) -> None:
        self._tracker = self._make()

    def update(self, dets: np.ndarray, embeddings: np.ndarray | None = None, frame: int | None = None) -> np.ndarray:
        d = np.asarray(dets, np.float64).reshape(-1, np.shape(dets)[-1] if len(dets) else 5)
        det = self._sv.Detections(
            xyxy=d[:, :4].astype(np.float32), confidence=d[:, 4].astype(np.float32), class_id=np.zeros(len(d), int)
        )
        out = self._tracker.update(det)
        ids = np.asarray(out.tracker_id if out.tracker_id is not None else np.zeros(0), np.int64)
        keep = ids >= 0
        if not keep.any():
            return np.zeros((0, 6))
        return np.concatenate(
            [out.xyxy[keep].astype(np.float64), ids[keep, None] + 1.0, out.confidence[keep, None].astype(np.float64)],
            1,
        )


def build_baseline(name: str, image_size: tuple[int, int], **params: Any) -> BoxmotTracker | RoboflowTracker:
    """Build baseline ``name`` for a sequence of ``image_size`` with its defaults overridden by ``params``."""
    if name in BOXMOT:
        return BoxmotTracker(name, image_size, **params)
    if name in ROBOFLOW:
        return RoboflowTracker(name, image_size, **params)
    raise SctmotError(f"unknown baseline tracker {name!r}; known: {', '.join(baseline_names())}")
