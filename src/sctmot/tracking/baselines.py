"""Adapters that give third-party trackers the :class:`~sctmot.tracking.SCTTracker` interface.

Only the benchmark imports this module, and each adapter imports its library when it is built:
boxmot is AGPL-3.0 and an optional extra (``pip install sctmot[baselines]``), never a dependency
of the tracker itself.

- boxmot 25.0.0: ``bytetrack``, ``ocsort``, ``hybridsort``, ``botsort``, ``deepocsort``, all with
  appearance embeddings and camera-motion compensation off (no ReID weights are loaded, nothing
  is downloaded). boxmot wants an image on its first update (it normalises some association
  modes by the frame size); a blank image of the sequence's size is passed.
- boxmot's BoT-SORT and Deep OC-SORT fed *our* appearance embeddings (``botsort-app``, ``deepocsort-app``: its
  ReID association on, with the part embeddings of :mod:`sctmot.models.appearance` flattened to one vector per
  detection; still no ReID model of its own). Their ``uses_embeddings`` tells the benchmark to embed every
  detection for them.
- roboflow ``trackers`` (Apache-2.0): ``rf-sort``, ``rf-bytetrack``, ``rf-ocsort``.

Every adapter follows the :class:`~sctmot.tracking.Tracker` contract and registers in
:data:`~sctmot.tracking.TRACKERS` with its tuning grid (``search_space``) next to it.

Example (needs the ``baselines`` extra):
    >>> import numpy as np
    >>> from sctmot.tracking import TRACKERS
    >>> trk = TRACKERS.get("bytetrack").from_params((640, 480), {"track_thresh": 0.5})
    >>> trk.update(np.array([[10.0, 10, 30, 30, 0.9]])).shape  # ByteTrack starts tracks in the first frame
    (1, 6)
"""

from __future__ import annotations

import importlib
import logging
from collections.abc import Callable, Mapping
from typing import Any, ClassVar

import numpy as np

from sctmot.errors import SctmotError
from sctmot.registry import check_settings
from sctmot.tracking.base import TRACKERS
from sctmot.tracking.tracker import check_detections, check_image_size


def _import(module: str) -> Any:
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise SctmotError(
            f"baseline trackers need {module!r} ({exc}); install them with: pip install 'sctmot[baselines]'"
        ) from None


def _build(tracker: BoxmotTracker | RoboflowTracker, what: str) -> None:
    """The first ``reset``, with a library's complaint about a parameter as one clear error."""
    try:
        tracker.reset()
    except TypeError as exc:
        raise SctmotError(f"{what}: {exc}") from None


class Baseline:
    """Shared construction of the adapters: ``from_params`` merges ``config`` (defaults) and ``params``."""

    search_space: ClassVar[dict[str, list[Any]]] = {}
    #: Whether ``update`` reads appearance embeddings (for every detection, not only the confident ones).
    uses_embeddings: ClassVar[bool] = False
    motion_swappable: ClassVar[bool] = False

    @classmethod
    def from_params(
        cls, image_size: tuple[int, int], params: Mapping[str, Any], config: Mapping[str, Any] | None = None
    ) -> Baseline:
        """A tracker for ``image_size`` with its library defaults overridden by ``config``, then ``params``."""
        return cls(image_size, **{**(config or {}), **params})

    def _checked(self, dets: Any, frame: int | None) -> tuple[np.ndarray, np.ndarray]:
        """Boxes and scores of one frame's ``dets``, checked with :class:`SCTTracker`'s rules; errors name ``frame``
        (default: the updates since the last reset, this one included; ``reset`` sets ``_seen`` to 0)."""
        checked = check_detections(dets, self._seen + 1 if frame is None else frame)
        self._seen += 1
        return checked


class BoxmotTracker(Baseline):
    """A boxmot 25.0.0 tracker behind the sctmot interface.

    Subclasses name the boxmot class (``boxmot_class``) and the keyword arguments that switch off ReID and
    camera-motion compensation (``fixed``).

    Args:
        image_size: ``(width, height)`` of the sequence (for the blank frame boxmot wants).
        params: overrides of the tracker's own defaults (e.g. ``track_thresh``).
    """

    boxmot_class: ClassVar[str] = ""
    fixed: ClassVar[dict[str, Any]] = {}

    def __init__(self, image_size: tuple[int, int], **params: Any) -> None:
        boxmot = _import("boxmot")
        cls = getattr(boxmot, self.boxmot_class)  # boxmot imports lazily; importing re-configures its logger
        check_settings(cls, params, f"boxmot {self.boxmot_class}")
        self._make: Callable[[], Any] = lambda: cls(**{**self.fixed, **params})
        w, h = check_image_size(image_size)
        self._image = np.zeros((h, w, 3), np.uint8)
        _build(self, f"boxmot {self.boxmot_class}")

    def reset(self) -> None:
        logging.getLogger("boxmot").setLevel(logging.WARNING)  # boxmot logs every tracker's settings at INFO
        self._tracker = self._make()
        self._seen = 0
        self._with_embeddings = 0  # boxmot Detections.sample_id

    def update(self, dets: np.ndarray, embeddings: np.ndarray | None = None, frame: int | None = None) -> np.ndarray:
        boxes, scores = self._checked(dets, frame)
        d = np.zeros((len(boxes), 6))  # class 0 for every UAV
        d[:, :4], d[:, 4] = boxes, scores
        if self.uses_embeddings and embeddings is not None and len(d):
            e = np.asarray(embeddings, np.float32)
            return self._update_with(d, e.reshape(len(d), int(np.prod(e.shape[1:]))))
        out = self._tracker.update(d, self._image)  # (M, 8) x1, y1, x2, y2, id, conf, cls, det_ind
        if len(out) == 0:
            return np.zeros((0, 6))
        res = np.asarray(out[:, :6], np.float64)
        res[:, 4] += 1  # boxmot ids start at 0
        return res

    def _update_with(self, d: np.ndarray, embeddings: np.ndarray) -> np.ndarray:
        """One update with external embeddings ``(N, D)`` (boxmot takes them only inside its ``Detections``)."""
        import torch
        from boxmot.structures.detections import Detections
        from boxmot.structures.geometry import Boxes

        self._with_embeddings += 1
        dets = Detections(
            Boxes(torch.from_numpy(d[:, :4].astype(np.float32))),
            torch.from_numpy(d[:, 4].astype(np.float32)),
            torch.zeros(len(d), dtype=torch.int64),
            sample_id=str(self._with_embeddings),
            embeddings=torch.from_numpy(np.ascontiguousarray(embeddings)),
        )
        out = self._tracker.update(dets, self._image)
        if len(out.track_ids) == 0:
            return np.zeros((0, 6))
        boxes = out.geometry.values.numpy().astype(np.float64)
        ids = out.track_ids.numpy().astype(np.float64) + 1  # boxmot ids start at 0
        return np.concatenate([boxes, ids[:, None], out.scores.numpy().astype(np.float64)[:, None]], 1)


class RoboflowTracker(Baseline):
    """A roboflow ``trackers`` tracker behind the sctmot interface (unconfirmed tracks are not output).

    Subclasses name the ``trackers`` class (``roboflow_class``).

    Args:
        image_size: unused (kept for a uniform constructor).
        params: overrides of the tracker's own defaults.
    """

    roboflow_class: ClassVar[str] = ""

    def __init__(self, image_size: tuple[int, int], **params: Any) -> None:
        check_image_size(image_size)  # unused here, but a wrong one is a mistake all the same
        trackers = _import("trackers")
        self._sv = _import("supervision")
        cls = getattr(trackers, self.roboflow_class)
        check_settings(cls, params, f"trackers {self.roboflow_class}")
        self._make: Callable[[], Any] = lambda: cls(**params)
        _build(self, f"trackers {self.roboflow_class}")

    def reset(self) -> None:
        self._tracker = self._make()
        self._seen = 0

    def update(self, dets: np.ndarray, embeddings: np.ndarray | None = None, frame: int | None = None) -> np.ndarray:
        boxes, scores = self._checked(dets, frame)
        det = self._sv.Detections(
            xyxy=boxes.astype(np.float32), confidence=scores.astype(np.float32), class_id=np.zeros(len(boxes), int)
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


_OCSORT_GRID = {"det_thresh": [0.3, 0.5], "iou_threshold": [0.1, 0.3], "asso_func": ["iou", "giou"]}


@TRACKERS.register("bytetrack")
class ByteTrack(BoxmotTracker):
    boxmot_class = "ByteTrack"
    search_space = {"track_thresh": [0.45, 0.6], "match_thresh": [0.8, 0.95], "track_buffer": [25, 50]}


@TRACKERS.register("ocsort")
class OcSort(BoxmotTracker):
    boxmot_class = "OcSort"
    search_space = _OCSORT_GRID


@TRACKERS.register("hybridsort")
class HybridSort(BoxmotTracker):
    boxmot_class = "HybridSort"
    fixed = {"use_embeddings": False, "cmc_method": None}
    search_space = _OCSORT_GRID


@TRACKERS.register("botsort")
class BotSort(BoxmotTracker):
    boxmot_class = "BotSort"
    fixed = {"use_embeddings": False, "use_cmc": False}
    search_space = {"track_high_thresh": [0.5, 0.6], "new_track_thresh": [0.6, 0.7], "match_thresh": [0.8, 0.95]}


@TRACKERS.register("deepocsort")
class DeepOcSort(BoxmotTracker):
    boxmot_class = "DeepOcSort"
    fixed = {"use_embeddings": False, "cmc_off": True}
    search_space = _OCSORT_GRID


@TRACKERS.register("botsort-app")
class BotSortAppearance(BotSort):
    fixed = {"use_embeddings": True, "use_cmc": False}
    uses_embeddings = True


@TRACKERS.register("deepocsort-app")
class DeepOcSortAppearance(DeepOcSort):
    fixed = {"use_embeddings": True, "cmc_off": True}
    uses_embeddings = True


_RF_GRID = {"track_activation_threshold": [0.5, 0.7], "minimum_iou_threshold": [0.05, 0.2]}


@TRACKERS.register("rf-sort")
class RfSort(RoboflowTracker):
    roboflow_class = "SORTTracker"
    search_space = _RF_GRID


@TRACKERS.register("rf-bytetrack")
class RfByteTrack(RoboflowTracker):
    roboflow_class = "ByteTrackTracker"
    search_space = _RF_GRID


@TRACKERS.register("rf-ocsort")
class RfOcSort(RoboflowTracker):
    roboflow_class = "OCSORTTracker"
    search_space = {"high_conf_det_threshold": [0.5, 0.7], "minimum_iou_threshold": [0.1, 0.3]}
