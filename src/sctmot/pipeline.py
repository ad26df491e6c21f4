"""The image pipeline, frame by frame: frames -> detector -> detections (and, next, fusion, appearance, tracker).

Today this module runs the detector over frame sources and MOT sequences (``sctmot detect``); the per-frame
:class:`Pipeline` that feeds the tracker's state back into the detector's fusion hook builds on it.

Example:
    >>> import numpy as np
    >>> from sctmot.models.detector import Detector, DetectorConfig
    >>> det = Detector(DetectorConfig.preset("nano", input_size=(64, 64))).eval()
    >>> frames = [(1, np.zeros((48, 64, 3), np.uint8)), (2, np.zeros((48, 64, 3), np.uint8))]
    >>> table = detect_frames(det, frames, batch=2, min_score=0.99)
    >>> len(table)
    0
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np

from sctmot.io.frames import MotSequenceSource
from sctmot.io.mot import MotTable, Sequence, write_det

__all__ = ["DEFAULT_DETECTOR", "detect_frames", "detect_sequences"]

#: The bundled detector every verb uses unless told otherwise.
DEFAULT_DETECTOR = "detector-nano-synthswarm"


def detect_frames(detector, source: Iterable[tuple[int, np.ndarray]], batch: int, min_score: float) -> MotTable:
    """Detections of every ``(frame, BGR image)`` of ``source`` as a MOT table (ids ``-1``, boxes xywh).

    Args:
        detector: a :class:`~sctmot.models.detector.Detector`.
        source: ``(frame number, (H, W, 3) uint8 BGR)`` pairs.
        batch: frames per forward pass.
        min_score: detections scored below it are dropped.
    """
    frames: list[int] = []
    boxes: list[np.ndarray] = []
    scores: list[np.ndarray] = []
    pending: list[tuple[int, np.ndarray]] = []

    def flush() -> None:
        for (f, _), d in zip(pending, detector.detect([img for _, img in pending]), strict=True):
            keep = d.scores.numpy() >= min_score
            xyxy = d.boxes.numpy()[keep].astype(np.float64)
            frames.extend([f] * int(keep.sum()))
            boxes.append(np.concatenate([xyxy[:, :2], xyxy[:, 2:] - xyxy[:, :2]], 1))  # (K, 4) xywh
            scores.append(d.scores.numpy()[keep].astype(np.float64))
        pending.clear()

    for f, img in source:
        pending.append((f, img))
        if len(pending) == batch:
            flush()
    if pending:
        flush()
    if not frames:
        return MotTable.empty()
    return MotTable.from_arrays(frames, np.full(len(frames), -1), np.concatenate(boxes), np.concatenate(scores))


def detect_sequences(
    detector, seqs: list[Sequence], out_dir: str | Path, batch: int = 4, min_score: float = 0.05, progress: bool = True
) -> tuple[int, int]:
    """Run ``detector`` on every frame of ``seqs`` and write ``out_dir/<SEQ>.txt`` (MOT det files, which
    ``sctmot track --detections`` reads); returns ``(detections, frames)``.

    Every image folder is checked before the first frame is read.
    """
    from tqdm import tqdm

    sources = [MotSequenceSource(s.path) for s in seqs]
    total = sum(len(s) for s in sources)
    n_det = 0
    with tqdm(total=total, unit="frame", desc="detect", disable=not progress) as bar:
        for seq, src in zip(seqs, sources, strict=True):
            bar.set_postfix_str(seq.name)
            table = detect_frames(detector, _counting(src, bar), batch, min_score)
            write_det(table, Path(out_dir) / f"{seq.name}.txt")
            n_det += len(table)
    return n_det, total


def _counting(source: Iterable[tuple[int, np.ndarray]], bar) -> Iterable[tuple[int, np.ndarray]]:
    """``source`` advancing the progress bar per frame read."""
    for item in source:
        yield item
        bar.update(1)
