"""Running a tracker over a whole sequence of detections (shared by ``sctmot track`` and the benchmark).

Example:
    >>> import numpy as np
    >>> from sctmot.io import MotTable
    >>> from sctmot.tracking import SCTTracker, TrackerConfig
    >>> dets = MotTable.from_arrays([1, 2], [-1, -1], [[10, 10, 8, 8], [11, 10, 8, 8]], score=[0.9, 0.9])
    >>> res = track_frames(SCTTracker(TrackerConfig("cv", smoothing=0), (64, 48)), frame_arrays(dets, 2))
    >>> res.frame.tolist(), res.ids.tolist(), res.boxes[1].tolist()
    ([1, 2], [1, 1], [11.0, 10.0, 8.0, 8.0])
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sctmot.errors import SctmotError
from sctmot.io.mot import MotTable, Sequence
from sctmot.tracking.base import Tracker
from sctmot.tracking.cmc import CameraMotion, CMCConfig

if TYPE_CHECKING:
    from sctmot.tracking.tracker import TrackerConfig


def frame_arrays(dets: MotTable, seq_length: int) -> list[np.ndarray]:
    """Per-frame ``(N, 5)`` ``[x1, y1, x2, y2, score]`` arrays for frames 1..seq_length."""
    out = [np.zeros((0, 5)) for _ in range(seq_length)]
    for f in dets.frames():
        rows = dets.at_frame(f)
        out[f - 1] = np.concatenate([rows.xyxy, rows.score[:, None]], 1)
    return out


def tracks_to_table(rows: np.ndarray) -> MotTable:
    """``(K, 7)`` ``[frame, x1, y1, x2, y2, id, score]`` rows as a results :class:`MotTable`."""
    xywh = np.concatenate([rows[:, 1:3], rows[:, 3:5] - rows[:, 1:3]], 1)
    return MotTable.from_arrays(rows[:, 0], rows[:, 5], xywh, rows[:, 6], -np.ones(len(rows)), -np.ones(len(rows)))


def confident_embeddings(appearance: Any, image: np.ndarray, dets: np.ndarray, high_thresh: float) -> np.ndarray:
    """``(N, n, d)`` part embeddings of ``dets`` ``(N, 5)`` in ``image`` by the appearance branch ``appearance``:
    computed for the detections scored at or above ``high_thresh``, zeros for the rest (the tracker matches those
    by IoU and never reads their rows)."""
    c = appearance.config
    out = np.zeros((len(dets), c.parts, c.dim), np.float32)
    hi = dets[:, 4] >= high_thresh if len(dets) else np.zeros(0, bool)
    if hi.any():
        out[hi] = appearance.embed(image, dets[hi, :4])
    return out


def sequence_embeddings(
    appearance: Any, frames: Iterable[tuple[int, np.ndarray]], per_frame: list[np.ndarray], high_thresh: float
) -> list[np.ndarray | None]:
    """:func:`confident_embeddings` of every frame of a sequence: ``frames`` yields ``(frame number, image)``,
    ``per_frame[f - 1]`` are frame f's detections; a frame without an image (skipped as corrupt) gets ``None``."""
    out: list[np.ndarray | None] = [None] * len(per_frame)
    for f, img in frames:
        if 1 <= f <= len(per_frame):
            out[f - 1] = confident_embeddings(appearance, img, per_frame[f - 1], high_thresh)
    return out


def track_frames(
    tracker: Tracker,
    per_frame: list[np.ndarray],
    on_frame: Callable[[int], Any] | None = None,
    images: Iterable[np.ndarray] | None = None,
    cmc: CameraMotion | None = None,
    embeddings: list[np.ndarray | None] | None = None,
) -> MotTable:
    """Feed frames 1..len(per_frame) to ``tracker.update`` and collect the results as a MOT table.

    Args:
        tracker: a :class:`~sctmot.tracking.Tracker`.
        per_frame: detections per frame, from :func:`frame_arrays`.
        on_frame: optional callback after each frame (e.g. a progress bar's ``update``).
        images: the frames, one per entry of ``per_frame`` (needed by ``cmc``).
        cmc: camera-motion compensation: each frame's camera motion is applied to the tracker
            (``apply_camera_motion``) before its update.
        embeddings: appearance embeddings per frame (:func:`sequence_embeddings`), passed to ``update``.
    """
    if cmc is not None and images is None:
        raise SctmotError("camera-motion compensation needs the frames (images)")
    frames = iter(images) if images is not None else None
    rows = []
    for f, dets in enumerate(per_frame, 1):
        if cmc is not None:
            tracker.apply_camera_motion(cmc.estimate(next(frames)))
        out = tracker.update(dets, None if embeddings is None else embeddings[f - 1])
        if cmc is not None:
            cmc.mask_boxes(out[:, :4])
        if len(out):
            rows.append(np.concatenate([np.full((len(out), 1), f), out], 1))
        if on_frame is not None:
            on_frame(1)
    return tracks_to_table(np.concatenate(rows) if rows else np.zeros((0, 7)))


def track_sequences(
    seqs: list[Sequence],
    detections: dict[str, MotTable],
    config: TrackerConfig,
    out_dir: str | Path,
    progress: bool = True,
    cmc: CMCConfig | None = None,
    appearance: Any = None,
    predictor: Any = None,
) -> int:
    """Track every sequence on its detections with :class:`~sctmot.tracking.SCTTracker` and write
    ``out_dir/<SEQ>.txt`` (MOTChallenge results); returns the number of frames tracked.

    One tracker per sequence, sized to its frames; the motion predictor is loaded once for all of them. With
    ``cmc`` (method other than ``none``) the frames of the sequences that have them are read for camera-motion
    compensation, and with ``appearance`` (an :class:`~sctmot.models.appearance.AppearanceBranch`) for the
    detections' embeddings (M_A). ``predictor``: an already built main predictor (default: the config's, shared).
    """
    from tqdm import tqdm

    from sctmot.io.frames import MotSequenceSource
    from sctmot.io.mot import write_results
    from sctmot.tracking.tracker import SCTTracker

    total = sum(s.info.seq_length for s in seqs)
    with tqdm(total=total, desc="track", unit="frame", leave=False, disable=not progress) as bar:
        for seq in seqs:
            tracker = SCTTracker(config, (seq.info.im_width, seq.info.im_height), predictor)
            per_frame = frame_arrays(detections[seq.name], seq.info.seq_length)
            embeds = None
            if appearance is not None and seq.has_images:
                embeds = sequence_embeddings(appearance, MotSequenceSource(seq.path), per_frame, config.high_thresh)
            if cmc is not None and cmc.method != "none" and seq.has_images:
                images = (img for _, img in MotSequenceSource(seq.path))
                res = track_frames(tracker, per_frame, bar.update, images, CameraMotion(cmc), embeds)
            else:
                res = track_frames(tracker, per_frame, bar.update, embeddings=embeds)
            write_results(res, Path(out_dir) / f"{seq.name}.txt")
    return total
