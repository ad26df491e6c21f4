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

import itertools
from collections.abc import Callable, Iterable, Iterator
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


def aligned_images(frames: Iterable[tuple[int, np.ndarray]], length: int) -> Iterator[np.ndarray | None]:
    """Frame f's image for f = 1..length from ``(frame number, image)`` pairs in order, ``None`` where the source
    has none (a frame skipped as corrupt), so per-frame streams stay in step with the detections."""
    it = iter(frames)
    nxt = next(it, None)
    for f in range(1, length + 1):
        while nxt is not None and nxt[0] < f:
            nxt = next(it, None)
        if nxt is not None and nxt[0] == f:
            yield nxt[1]
            nxt = next(it, None)
        else:
            yield None


def iter_track_frames(
    tracker: Tracker,
    per_frame: list[np.ndarray],
    images: Iterable[np.ndarray | None] | None = None,
    cmc: CameraMotion | None = None,
    embeddings: Iterable[np.ndarray | None] | Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> Iterator[tuple[int, np.ndarray]]:
    """Feed frames 1..len(per_frame) to ``tracker.update``, yielding ``(frame, tracks (M, 6))`` as each is done.

    Args:
        tracker: a :class:`~sctmot.tracking.Tracker`.
        per_frame: detections per frame, from :func:`frame_arrays`.
        images: the frames in step with ``per_frame`` (``None`` entries: no image for that frame), read one at a
            time; needed by ``cmc`` and by an ``embeddings`` callable.
        cmc: camera-motion compensation: each frame's camera motion is applied to the tracker
            (``apply_camera_motion``) before its update (a frame without an image is not estimated).
        embeddings: per-frame appearance embeddings passed to ``update`` (a list or any iterable in step with
            ``per_frame``), or a function ``(image, dets) -> embeddings`` called on each frame's image.
    """
    if (cmc is not None or callable(embeddings)) and images is None:
        raise SctmotError("camera-motion compensation and on-the-fly embeddings need the frames (images)")
    frames = iter(images) if images is not None else itertools.repeat(None)
    embeds = None if embeddings is None or callable(embeddings) else iter(embeddings)
    for f, dets in enumerate(per_frame, 1):
        image = next(frames, None)
        if cmc is not None and image is not None:
            tracker.apply_camera_motion(cmc.estimate(image))
        if callable(embeddings):
            e = None if image is None else embeddings(image, dets)
        else:
            e = None if embeds is None else next(embeds, None)
        out = tracker.update(dets, e)
        if cmc is not None and image is not None:
            cmc.mask_boxes(out[:, :4])
        yield f, out


def track_frames(
    tracker: Tracker,
    per_frame: list[np.ndarray],
    on_frame: Callable[[int], Any] | None = None,
    images: Iterable[np.ndarray | None] | None = None,
    cmc: CameraMotion | None = None,
    embeddings: Iterable[np.ndarray | None] | Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> MotTable:
    """:func:`iter_track_frames` collected as one MOT table (the benchmarks' form); ``on_frame`` is called with 1
    after each frame (e.g. a progress bar's ``update``)."""
    rows = []
    for f, out in iter_track_frames(tracker, per_frame, images, cmc, embeddings):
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
    ``out_dir/<SEQ>.txt`` (MOTChallenge results) frame by frame; returns the number of frames tracked.

    One tracker per sequence, sized to its frames; the motion predictor is loaded once for all of them. With
    ``cmc`` (method other than ``none``) and with ``appearance`` (an
    :class:`~sctmot.models.appearance.AppearanceBranch`, for the detections' embeddings, M_A) the frames of the
    sequences that have them are read, once, one at a time. Results are written (and flushed) as each frame is
    done, so memory stays flat over any length and an interrupted run keeps the frames done.
    ``predictor``: an already built main predictor (default: the config's, shared).
    """
    from tqdm import tqdm

    from sctmot.io.frames import MotSequenceSource
    from sctmot.io.mot import ResultsWriter
    from sctmot.tracking.tracker import SCTTracker

    total = sum(s.info.seq_length for s in seqs)
    with tqdm(total=total, desc="track", unit="frame", leave=False, disable=not progress) as bar:
        for seq in seqs:
            tracker = SCTTracker(config, (seq.info.im_width, seq.info.im_height), predictor)
            n = seq.info.seq_length
            per_frame = frame_arrays(detections[seq.name], n)
            use_cmc = cmc is not None and cmc.method != "none" and seq.has_images
            embed = None
            if appearance is not None and seq.has_images:

                def embed(image: np.ndarray, dets: np.ndarray) -> np.ndarray:
                    return confident_embeddings(appearance, image, dets, config.high_thresh)

            images = aligned_images(MotSequenceSource(seq.path), n) if use_cmc or embed is not None else None
            frames = iter_track_frames(tracker, per_frame, images, CameraMotion(cmc) if use_cmc else None, embed)
            with ResultsWriter(Path(out_dir) / f"{seq.name}.txt") as writer:
                for f, out in frames:
                    writer.write(tracks_to_table(np.concatenate([np.full((len(out), 1), f), out], 1)))
                    bar.update(1)
    return total
