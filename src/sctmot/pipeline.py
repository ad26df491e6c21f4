"""The online SCT-MOT pipeline, frame by frame: frame -> detector (+ fusion hook) -> tracker -> tracks.

:class:`Pipeline` owns the detector and the tracker (the appearance branch joins them when it exists). Each
:meth:`Pipeline.step` detects one frame and tracks it; when the detector's fusion module reads track priors
(TG-STFF, IMA), the tracker's forecast for that frame is handed to it first (:class:`~sctmot.models.fusion.
TrackPriors`, in the detector's input pixels), so the hook sees the tracker's state of frame t-1 while frame t is
detected. With the default ``identity`` fusion no prior is built.

Live detections are quantised as a MOT detection file stores them (boxes to 0.01 px, scores to 1e-4), so
``sctmot track VIDEO`` and ``sctmot detect`` + ``sctmot track --detections`` give the same tracks.

Example:
    >>> import numpy as np
    >>> from sctmot.models.detector import Detector, DetectorConfig
    >>> det = Detector(DetectorConfig.preset("nano", input_size=(64, 64))).eval()
    >>> pipe = Pipeline(detector=det)
    >>> out = pipe.step(np.zeros((48, 64, 3), np.uint8))
    >>> out.frame, out.tracks.shape[1], out.detections.shape[1]
    (1, 6, 5)
    >>> table = detect_frames(det, [(1, np.zeros((48, 64, 3), np.uint8))], batch=1, min_score=0.99)
    >>> len(table)
    0
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sctmot.config import load_config
from sctmot.errors import SctmotError
from sctmot.io.frames import FrameSource, MotSequenceSource, open_frames
from sctmot.io.mot import MotTable, Sequence, _fmt, write_det
from sctmot.tracking.tracker import SCTTracker, TrackerConfig

if TYPE_CHECKING:
    from sctmot.models.detector import Detector

__all__ = ["DEFAULT_DETECTOR", "FrameTracks", "Pipeline", "PipelineConfig", "detect_frames", "detect_sequences"]

#: The bundled detector every verb uses unless told otherwise.
DEFAULT_DETECTOR = "detector-nano-synthswarm"


@dataclass
class PipelineConfig:
    """Every setting of :class:`Pipeline` (preset ``configs/pipeline.yaml`` writes out these defaults).

    Attributes:
        detector: detector weights, a path or a bundled name.
        input_size: the detector's network input ``(W, H)`` (``None``: the weights' own).
        min_score: detections scored below it are dropped (the detector keeps >= 0.01; the tracker ignores
            detections below its ``low_thresh``).
        threads: torch CPU threads for the detector (0: leave the process's setting). The tracker's learned
            predictor runs with one thread whatever this is.
        tracker: the tracker's settings.
    """

    detector: str = DEFAULT_DETECTOR
    input_size: tuple[int, int] | None = None
    min_score: float = 0.05
    threads: int = 0
    tracker: TrackerConfig = field(default_factory=TrackerConfig)


@dataclass
class FrameTracks:
    """What :meth:`Pipeline.step` returns for one frame.

    Attributes:
        frame: 1-based frame number.
        tracks: ``(M, 6)`` ``[x1, y1, x2, y2, track_id, score]`` (the tracker's output).
        coasting: ``(M,)`` True for tracks missed in this frame and reported at their predicted position.
        detections: ``(N, 5)`` ``[x1, y1, x2, y2, score]``, the detector's output fed to the tracker.
    """

    frame: int
    tracks: np.ndarray
    coasting: np.ndarray
    detections: np.ndarray

    def table(self) -> MotTable:
        """The tracks as MOT result rows of this frame."""
        t = self.tracks
        xywh = np.concatenate([t[:, :2], t[:, 2:4] - t[:, :2]], 1)
        return MotTable.from_arrays(np.full(len(t), self.frame), t[:, 4], xywh, t[:, 5])


def file_precision(xyxy: np.ndarray, scores: np.ndarray) -> np.ndarray:
    """``(N, 5)`` ``[x1, y1, x2, y2, score]`` as a MOT detection file holds them and reading it gives them back:
    ``x, y, w, h`` to 0.01 px and scores to 1e-4, corners recomputed as ``x + w``, ``y + h``."""
    xyxy = np.asarray(xyxy, np.float64).reshape(-1, 4)
    xywh = np.concatenate([xyxy[:, :2], xyxy[:, 2:] - xyxy[:, :2]], 1)
    q = np.array([float(_fmt(v)) for v in xywh.ravel()]).reshape(-1, 4)
    s = np.array([float(f"{v:.4f}") for v in np.asarray(scores, np.float64)])
    return np.concatenate([q[:, :2], q[:, :2] + q[:, 2:], s[:, None]], 1)


class Pipeline:
    """Detector + tracker, frame by frame (see the module docstring).

    Args:
        config: settings (default: :class:`PipelineConfig` ()).
        detector: an already built detector (overrides ``config.detector`` / ``input_size``).
        tracker: an already built tracker (overrides ``config.tracker``).

    Example (three lines, bundled weights)::

        pipe = Pipeline()
        for out in pipe.run("flight.mp4"):
            print(out.frame, out.tracks)
    """

    def __init__(
        self, config: PipelineConfig | None = None, detector: Detector | None = None, tracker: SCTTracker | None = None
    ) -> None:
        import torch

        from sctmot.models.detector import load_detector

        self.config = c = config or PipelineConfig()
        if c.threads:
            torch.set_num_threads(c.threads)
        if detector is None:
            detector = load_detector(c.detector, input_size=c.input_size).fuse_for_inference()
        self.detector = detector
        self.tracker = tracker if tracker is not None else SCTTracker(c.tracker)
        self.reset()

    @classmethod
    def from_yaml(cls, preset_or_path: str | Path | None = None, **overrides: Any) -> Pipeline:
        """A pipeline from ``configs/<name>.yaml`` or a YAML path (default: ``pipeline``)."""
        from dataclasses import replace

        return cls(replace(load_config(PipelineConfig, preset_or_path or "pipeline"), **overrides))

    def reset(self, image_size: tuple[int, int] | None = None) -> None:
        """Start a new video: the tracker forgets every track (ids restart at 1); frame numbers restart at 1."""
        self.tracker.reset(image_size)
        self.frame = 0
        self._size: tuple[int, int] | None = None if image_size is None else tuple(image_size)

    def step(self, image: np.ndarray, frame: int | None = None) -> FrameTracks:
        """Detect and track one ``(H, W, 3)`` uint8 BGR frame; ``frame`` defaults to the previous one + 1."""
        frame = self.frame + 1 if frame is None else int(frame)
        size = (int(image.shape[1]), int(image.shape[0]))
        if self._size is None:
            self._size = size
            self.tracker.reset(size)
        elif size != self._size:
            raise SctmotError(f"frame {frame}: size {size[0]}x{size[1]} differs from the video's {self._size}")
        priors = self._priors(size) if getattr(self.detector.fusion, "uses_priors", False) else None
        det = self.detector.detect([image], priors)[0]
        keep = det.scores.numpy() >= self.config.min_score
        dets = file_precision(det.boxes.numpy()[keep], det.scores.numpy()[keep])
        tracks = self.tracker.update(dets, frame=frame)
        self.frame = frame
        return FrameTracks(frame, tracks, self.tracker.coasting.copy(), dets)

    def run(self, source: str | Path | FrameSource) -> Iterator[FrameTracks]:
        """:meth:`step` over every frame of ``source`` (a video file, image folder or MOT sequence), after
        :meth:`reset`."""
        frames = source if isinstance(source, FrameSource) else open_frames(source)
        self.reset()
        for f, image in frames:
            yield self.step(image, f)

    def _priors(self, image_size: tuple[int, int]):
        """The tracker's forecast for the frame about to be detected, in the detector's input pixels."""
        import torch

        from sctmot.models.detector import Letterbox
        from sctmot.models.fusion import TrackPriors

        _, centres, sizes = self.tracker.predict()
        lb = Letterbox.fit(image_size, tuple(self.detector.cfg.input_size))
        pos = torch.tensor(centres * lb.scale + np.asarray(lb.pad), dtype=torch.float32)[None]  # (1, K, 2)
        wh = torch.tensor(sizes * lb.scale, dtype=torch.float32)[None]
        return TrackPriors(pos, wh, torch.ones(pos.shape[:2], dtype=torch.bool), None, tuple(self.detector.cfg.strides))


def detect_frames(
    detector: Detector, source: Iterable[tuple[int, np.ndarray]], batch: int, min_score: float
) -> MotTable:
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
    detector: Detector,
    seqs: list[Sequence],
    out_dir: str | Path,
    batch: int = 4,
    min_score: float = 0.05,
    progress: bool = True,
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
