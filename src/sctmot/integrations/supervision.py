"""supervision ``Detections`` in and out, so sctmot drops into code written for roboflow ``trackers``.

Example:
    >>> import numpy as np
    >>> import supervision as sv
    >>> from sctmot.tracking import SCTTracker, TrackerConfig
    >>> tracker = SCTTracker(TrackerConfig(predictor="cv", min_hits=1), image_size=(640, 480))
    >>> dets = sv.Detections(xyxy=np.array([[10.0, 10, 30, 30]]), confidence=np.array([0.9]))
    >>> update_with_detections(tracker, dets).tracker_id.tolist()
    [1]
    >>> to_array(dets).tolist()
    [[10.0, 10.0, 30.0, 30.0, 0.9]]
"""

from __future__ import annotations

import weakref
from typing import TYPE_CHECKING, Any

import numpy as np

from sctmot.errors import SctmotError

if TYPE_CHECKING:
    import supervision as sv

    from sctmot.tracking.base import Tracker

__all__ = ["to_array", "to_detections", "update_with_detections"]


def to_array(detections: sv.Detections) -> np.ndarray:
    """``(N, 5)`` ``[x1, y1, x2, y2, score]`` of a ``Detections`` (score 1 where it has no confidence)."""
    if not hasattr(detections, "xyxy"):
        raise TypeError(f"detections must be supervision.Detections, got {type(detections).__name__} (an (N, 5) "
                        "array goes to tracker.update directly)")  # fmt: skip
    xyxy = np.asarray(detections.xyxy, np.float64).reshape(-1, 4)
    conf = detections.confidence
    score = np.ones(len(xyxy)) if conf is None else np.asarray(conf, np.float64).reshape(-1)
    if len(score) != len(xyxy):
        raise SctmotError(f"Detections: {len(xyxy)} boxes but {len(score)} confidences")
    return np.concatenate([xyxy, score[:, None]], 1)


def to_detections(tracks: np.ndarray, coasting: np.ndarray | None = None) -> sv.Detections:
    """Tracker output ``(M, 6)`` ``[x1, y1, x2, y2, id, score]`` as ``Detections`` with ``tracker_id`` and
    ``class_id`` 0 (and, when given, ``data["coasting"]``, one flag per track: tracks reported at their predicted
    position)."""
    import supervision as sv

    t = np.asarray(tracks, np.float64)
    t = t.reshape(0, 6) if t.size == 0 else t
    if t.ndim != 2 or t.shape[1] != 6 or not np.isfinite(t).all():
        raise SctmotError(f"tracks must be a finite (M, 6) array [x1, y1, x2, y2, id, score], got {np.shape(tracks)}")
    data = {}
    if coasting is not None:
        flags = np.asarray(coasting, bool).reshape(-1)
        if len(flags) != len(t):
            raise SctmotError(f"coasting must hold one flag per track: {len(flags)} flags for {len(t)} tracks")
        data["coasting"] = flags
    return sv.Detections(xyxy=t[:, :4].astype(np.float32), confidence=t[:, 5].astype(np.float32),
                         class_id=np.zeros(len(t), int), tracker_id=t[:, 4].astype(int), data=data)  # fmt: skip


#: The IoU a track's box needs with a detection of its frame to carry that detection's ``class_id`` and ``data``.
MATCH_IOU = 0.3


def update_with_detections(tracker: Tracker, detections: sv.Detections) -> sv.Detections:
    """One frame: ``detections`` in, the tracks (``tracker_id`` set) out — supervision's tracker call shape.

    Each track keeps the ``class_id`` and ``data`` fields of the detection it was matched to in this frame: its
    box's best one-to-one IoU (>= :data:`MATCH_IOU`), as supervision's own trackers do. A track matched to none
    (a coasting track, reported at its predicted position, and rarely one whose box drifted from its detection)
    keeps the fields of its last matched frame, or, never matched, ``class_id`` 0 and each ``data`` array's zero
    (``""`` for text, 0, False): supervision's annotators index colours by class, so no id is negative. Without
    ``class_id`` in ``detections`` every ``class_id`` is 0.
    """
    from sctmot.boxes import iou_matrix
    from sctmot.tracking.association import assign

    if not callable(getattr(tracker, "update", None)):
        raise TypeError(f"tracker must have update(dets) (an SCTTracker or a TRACKERS entry), got "
                        f"{type(tracker).__name__}")  # fmt: skip
    dets = to_array(detections)
    out = to_detections(tracker.update(dets), getattr(tracker, "coasting", None))
    coasting = out.data.get("coasting", np.zeros(len(out), bool))
    live = np.flatnonzero(~coasting)
    m, _, _ = assign(iou_matrix(out.xyxy[live].astype(np.float64), dets[:, :4]), MATCH_IOU)
    rows, source = live[m[:, 0]], m[:, 1]
    last = _LAST_FIELDS.setdefault(tracker, {})  # tracker_id -> (class_id, {key: value}) of its last match
    ids = out.tracker_id.tolist()
    if detections.class_id is not None:
        out.class_id = np.array([last.get(i, (0, {}))[0] for i in ids], int)
        out.class_id[rows] = np.asarray(detections.class_id, int).reshape(-1)[source]
    for key, values in detections.data.items():
        if key in out.data:  # ours (coasting) is not overwritten
            continue
        values = np.asarray(values)
        out.data[key] = np.zeros((len(out), *values.shape[1:]), values.dtype)
        for row, i in enumerate(ids):
            if key in last.get(i, (0, {}))[1]:
                out.data[key][row] = last[i][1][key]
        out.data[key][rows] = values[source]
    for row in rows.tolist():
        last[ids[row]] = (int(out.class_id[row]), {k: out.data[k][row] for k in detections.data if k != "coasting"})
    return out


#: Per tracker (weakly: a tracker that is dropped takes its entry along), each track's fields at its last match.
_LAST_FIELDS: weakref.WeakKeyDictionary[Any, dict[int, tuple[int, dict[str, Any]]]] = weakref.WeakKeyDictionary()
