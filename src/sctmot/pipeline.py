"""The online SCT-MOT pipeline, frame by frame: frame -> detector (+ fusion hook) -> tracker -> tracks.

:class:`Pipeline` owns the detector, the appearance branch and the tracker. Each :meth:`Pipeline.step` detects
one frame, embeds its confident detections (part embeddings of their crops, :mod:`sctmot.models.appearance`) and
tracks it; when the detector's fusion module reads track priors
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

import dataclasses
import numbers
import os
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sctmot.config import check_argument
from sctmot.errors import SctmotError
from sctmot.io.frames import FrameSource, MotSequenceSource, open_frames
from sctmot.io.mot import MotTable, Sequence, _fmt, write_det
from sctmot.tracking.base import frame_number
from sctmot.tracking.cmc import CameraMotion, CMCConfig
from sctmot.tracking.sequence import confident_embeddings
from sctmot.tracking.tracker import SCTTracker, TrackerConfig

if TYPE_CHECKING:
    pass

__all__ = [
    "DEFAULT_APPEARANCE",
    "DEFAULT_DETECTOR",
    "FrameTracks",
    "Pipeline",
    "PipelineConfig",
    "TrackSummary",
    "detect_frames",
    "detect_sequences",
    "resolve_sources",
    "run_track",
    "track_source",
]

#: The bundled detector every verb uses unless told otherwise.
DEFAULT_DETECTOR = "detector-nano-synthswarm"
#: The bundled appearance branch of the pipeline (``--no-appearance``: motion only).
DEFAULT_APPEARANCE = "appearance-synthswarm"


@dataclass
class PipelineConfig:
    """Every setting of :class:`Pipeline` (preset ``configs/pipeline.yaml`` writes out these defaults).

    Attributes:
        detector: the detector: our weights (a path or a bundled name), an ``.onnx`` file or an ultralytics
            ``.pt`` file (:func:`sctmot.detectors.build_detector`).
        input_size: the detector's network input ``(W, H)`` (``None``: the weights' own).
        min_score: detections scored below it are dropped (the detector keeps >= 0.01; the tracker ignores
            detections below its ``low_thresh``).
        threads: CPU threads for the detector (0: the process's setting, one per core; onnxruntime: its own
            pool of as many). The tracker's learned predictor and the appearance branch run on one thread whatever
            this is (:mod:`sctmot.threads`).
        fusion: the detector's fusion hook (``none``, ``tgstff``, ``ima``; ``None``: the weights' own). On the
            bundled detector ``tgstff`` / ``ima`` load its bundled trained variants
            (:func:`~sctmot.models.detector.weights.trained_fusion`); otherwise a module the weights do not hold
            starts as initialised (TG-STFF and IMA: the identity until trained); ``none`` runs a fused detector
            unfused.
        cmc: camera-motion compensation (:mod:`sctmot.tracking.cmc`; ``method: none`` turns it off). It runs
            wherever frames are available (a ground-truth-only sequence tracked on its detection file has none).
        appearance: the appearance branch's weights (a path or a bundled name) giving the tracker M_A;
            ``None``: motion only (M_A = 1). It embeds the detections scored at or above the tracker's
            ``high_thresh`` (the others are matched by IoU).
        tracker: the tracker's settings (its ``posture_temperature`` is taken from the appearance weights).
        backend: ``auto`` (onnxruntime when the ``export`` extra is installed, else torch), ``torch`` (PyTorch
            eager) or ``onnxruntime``: our detector (unfused; ``auto`` keeps a fused one in PyTorch), the appearance
            branch and a learned predictor run from their ONNX exports, exported on first use and cached
            (:mod:`sctmot.export.runtime`). Outputs match PyTorch's to float32 rounding; faster on the CPU, quiet
            or busy (BENCHMARKS.md, "onnxruntime back-end"). Other detectors (``.onnx``, ultralytics, callables) run
            as they are.
        overlap: in :meth:`Pipeline.frames` and :meth:`Pipeline.run`, detect frame t+1 in a second thread while
            frame t is tracked (the same results; ignored for a detector whose fusion reads track priors, which
            need frame t's tracks first). ``False``: one thread, frame after frame.
    """

    detector: str = DEFAULT_DETECTOR
    input_size: tuple[int, int] | None = None
    min_score: float = 0.05
    threads: int = 0
    fusion: str | None = None
    cmc: CMCConfig = field(default_factory=CMCConfig)
    appearance: str | None = DEFAULT_APPEARANCE
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    backend: str = "auto"
    overlap: bool = True

    def check(self) -> PipelineConfig:
        """``self`` when every field is in range (the tracker's too), else one error naming the field. The verbs
        call it as soon as they have read ``--config`` and ``--set``, before any work; :class:`Pipeline` calls it.

        Example:
            >>> PipelineConfig(min_score=2.0).check()
            Traceback (most recent call last):
            ...
            sctmot.errors.SctmotError: pipeline config: min_score = 2.0 is out of range [0, 1]
        """
        from sctmot.export.runtime import BACKENDS

        kinds = {"min_score": (numbers.Real, "a number"), "threads": (numbers.Integral, "an integer")}
        kinds |= {"overlap": (bool | np.bool_, "true or false"), "backend": (str, "a name")}
        kinds |= {"cmc": (CMCConfig, "a CMCConfig")}
        kinds |= {"tracker": (TrackerConfig, "a TrackerConfig")}
        for name, (kind, what) in kinds.items():  # YAML and --set values are typed by from_dict: Python's mistakes
            value = getattr(self, name)
            if not isinstance(value, kind) or (name in ("min_score", "threads") and isinstance(value, bool)):
                raise SctmotError(f"pipeline config: {name} = {value!r} must be {what}")
        for name, optional in (("detector", False), ("appearance", True)):
            value = getattr(self, name)
            if not (isinstance(value, str | os.PathLike) and str(value)) and not (optional and value is None):
                raise SctmotError(f"pipeline config: {name} = {value!r} must be a weights file or a bundled name")
        if not 0 <= self.min_score <= 1:  # NaN fails too
            raise SctmotError(f"pipeline config: min_score = {self.min_score} is out of range [0, 1]")
        if not 0 <= self.threads <= 1024:
            raise SctmotError(f"pipeline config: threads = {self.threads} must be in [0, 1024] (0: one per core)")
        if self.backend not in BACKENDS:
            choices = f"{', '.join(BACKENDS[:-1])} or {BACKENDS[-1]}"
            raise SctmotError(f"pipeline config: backend = {self.backend!r} must be {choices}")
        size = self.input_size
        if size is not None and not (
            isinstance(size, (list, tuple))
            and len(size) == 2
            and all(isinstance(v, numbers.Integral) and not isinstance(v, bool) and v > 0 and v % 32 == 0 for v in size)
        ):
            raise SctmotError(f"pipeline config: input_size = {size!r} must be [W, H], positive multiples of 32")
        self.tracker.check()
        return self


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


def load_pipeline_config(
    preset_or_path: str | Path | None = None, overrides: dict[str, Any] | None = None, source: str = "overrides"
) -> PipelineConfig:
    """A :class:`PipelineConfig` from a pipeline YAML (``configs/pipeline.yaml``) or a tracker YAML (the
    ``tracker*`` presets: its fields become ``tracker:``), then dotted ``overrides``; an override whose first part
    is not a pipeline field is the tracker's (``spatial.sigma=0.8`` is ``tracker.spatial.sigma``). Errors in an
    override name ``source`` (the CLI passes ``"--set"``).

    Example:
        >>> cfg = load_pipeline_config("tracker-kalman", {"min_score": 0.1, "spatial.sigma": 0.8})
        >>> cfg.tracker.predictor, cfg.tracker.spatial.sigma, cfg.min_score
        ('kalman', 0.8, 0.1)
    """
    from dataclasses import fields

    from sctmot.config import config_path, from_dict, load_yaml, with_overrides

    if overrides is not None and not isinstance(overrides, Mapping):
        raise TypeError(f"overrides must be a mapping of dotted fields to values, got {type(overrides).__name__}")
    cfg = PipelineConfig()
    own = {f.name for f in fields(PipelineConfig)}
    if preset_or_path is not None:
        path = config_path(preset_or_path)
        data = load_yaml(path)
        loose = {k: v for k, v in data.items() if k not in own}  # tracker fields at the top, as --set takes them
        unknown = sorted(set(loose) - {f.name for f in fields(TrackerConfig)})
        if unknown:
            raise SctmotError(f"{path}: unknown field(s) {unknown}: neither a PipelineConfig nor a TrackerConfig field")
        section = data.get("tracker") or {}
        if loose and not isinstance(section, dict):
            raise SctmotError(f"{path}: tracker: must be a mapping of tracker fields, got {section!r}")
        if loose and set(loose) & set(section):
            raise SctmotError(f"{path}: {sorted(set(loose) & set(section))} set both at the top and under tracker:")
        if loose:
            data = {**{k: v for k, v in data.items() if k in own}, "tracker": {**loose, **section}}
        cfg = from_dict(PipelineConfig, data, str(path))
    params = {(k if k.split(".")[0] in own else f"tracker.{k}"): v for k, v in (overrides or {}).items()}
    return with_overrides(cfg, params, source).check()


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
        detector: a detector to use instead of ``config.detector``: our :class:`~sctmot.models.detector.Detector`,
            any :class:`~sctmot.detectors.FrameDetector` (ONNX, ultralytics) or a function ``image -> (boxes,
            scores)`` (see :mod:`sctmot.detectors`).
        tracker: an already built tracker (overrides ``config.tracker``).
        appearance: an appearance branch to use instead of ``config.appearance``
            (:class:`~sctmot.models.appearance.AppearanceBranch`, or anything with its ``embed(image, boxes)`` ->
            ``(N, parts, dim)`` and a ``config`` giving ``parts``, ``dim`` and ``posture_temperature``), or the
            name or path of its weights.

    Example (three lines, bundled weights)::

        pipe = Pipeline()
        for out in pipe.run("flight.mp4"):
            print(out.frame, out.tracks)
    """

    def __init__(
        self,
        config: PipelineConfig | None = None,
        detector: Any = None,
        tracker: SCTTracker | None = None,
        appearance: Any = None,
    ) -> None:
        import torch

        from sctmot.detectors import OnnxDetector, build_detector, detector_kind
        from sctmot.export import runtime

        what = "a PipelineConfig (load_pipeline_config(YAML) reads one)"
        check_argument(config, PipelineConfig, "config", what, "; the source goes to run(): Pipeline().run(SOURCE)")
        check_argument(tracker, SCTTracker, "tracker", "an SCTTracker")
        named = isinstance(appearance, str | Path)  # weights by path or bundled name, like config.appearance
        if not named and appearance is not None and not callable(getattr(appearance, "embed", None)):
            raise TypeError(f"appearance must be a branch with embed() or its weights' name or path, "
                            f"got {type(appearance).__name__}")  # fmt: skip
        needs = ("parts", "dim", "posture_temperature")  # the tracker's bank is sized and pooled by them
        app_config = getattr(appearance, "config", None)
        if not named and appearance is not None and not all(hasattr(app_config, a) for a in needs):
            raise TypeError(f"appearance: {type(appearance).__name__} has embed() but no config with "
                            f"{', '.join(needs)} (the tracker's appearance bank needs them; AppearanceConfig has "
                            "them)")  # fmt: skip
        config = config or PipelineConfig()
        if named:
            config, appearance = dataclasses.replace(config, appearance=str(appearance)), None
        self.config = c = config.check()
        if c.threads:
            torch.set_num_threads(c.threads)
        onnx = runtime.uses_onnx(c.backend)
        ours = detector is None and detector_kind(c.detector) == "sctmot"
        if ours and runtime.detector_on_onnx(c.backend, c.detector, c.fusion):
            detector = OnnxDetector(runtime.onnx_detector(c.detector, c.input_size, c.fusion), threads=c.threads)
        self.detector = build_detector(detector if detector is not None else c.detector, c.input_size, c.fusion)
        if appearance is None:
            appearance = runtime.onnx_appearance(c.appearance) if onnx else load_branch(c.appearance)
        self.appearance = appearance
        if tracker is None:
            predictor = runtime.onnx_predictor(c.tracker) if onnx else None
            tracker = SCTTracker(tracker_config(c.tracker, self.appearance), predictor=predictor)
        self.tracker = tracker
        self.cmc = CameraMotion(c.cmc)
        self._detecting = threading.Lock()  # one detection at a time: step() and frames()' worker share the model
        self._run: object | None = None  # the current frames()/run(): a newer one or reset() supersedes it
        self.roi_history = None  # TG-STFF's F_D (Eq. 12), when the detector's fusion reads RoI histories
        fusion = getattr(getattr(self.detector, "model", None), "fusion", None)
        if self.detector.uses_priors and getattr(fusion, "uses_history", False):
            from sctmot.models.fusion.history import RoIHistory

            self.roi_history = RoIHistory(fusion.history, fusion.strides)
            self.roi_history.attach(fusion)
        self.reset()

    def reset(self, image_size: tuple[int, int] | None = None) -> None:
        """Start a new video: the tracker forgets every track (ids restart at 1); frame numbers restart at 1.
        A :meth:`run` still iterating is superseded: it raises when next resumed (one tracker, one source)."""
        self._run = None
        self.tracker.reset(image_size)
        self.cmc.reset()
        if self.roi_history is not None:
            self.roi_history.reset()
        self.frame = 0
        self._size: tuple[int, int] | None = None if image_size is None else tuple(image_size)

    def step(self, image: np.ndarray, frame: int | None = None) -> FrameTracks:
        """Detect and track one ``(H, W, 3)`` uint8 BGR frame (grey ``(H, W)`` / ``(H, W, 1)`` and BGRA are
        converted); ``frame`` defaults to the previous one + 1."""
        frame = self.frame + 1 if frame is None else frame_number(frame)
        image = as_bgr(image, frame)
        self._check_size(image, frame)
        self._compensate(image)
        priors = self._priors(self._size) if self.detector.uses_priors else None
        with self._detecting:  # a suspended frames() may still be detecting its next frame
            boxes, scores = self.detector.detect(image, priors)
        return self._track(image, frame, boxes, scores)

    def run(self, source: str | int | os.PathLike | Iterable[tuple[int, np.ndarray]]) -> Iterator[FrameTracks]:
        """:meth:`step` over every frame of ``source`` (a video file, image folder, MOT sequence or camera index, or
        any iterable of ``(frame number, image)`` such as a :class:`~sctmot.io.frames.FrameSource`), after
        :meth:`reset`."""
        for out, _ in self.frames(source):
            yield out

    def frames(
        self, source: str | int | os.PathLike | Iterable[tuple[int, np.ndarray]]
    ) -> Iterator[tuple[FrameTracks, np.ndarray]]:
        """:meth:`run` with each frame's image next to its result (for drawing).

        With ``config.overlap`` and a detector that reads no track priors, a second thread reads and detects frame
        t+1 while frame t is embedded, tracked and handed to the caller: the same results as :meth:`step` frame by
        frame, in less time where the detector leaves a core idle (BENCHMARKS.md, "Pipeline vs detector,
        overlapped"). Each image must then be an array of its own, not a buffer the source refills (our sources,
        ``cv2.imread`` and ``VideoCapture.read()`` give new arrays; a refilled buffer is an error, not wrong tracks).
        """
        frames = _frame_pairs(source)
        self.reset()
        token = self._run = object()
        if not self.config.overlap or self.detector.uses_priors:
            for f, image in frames:
                self._still_current(token)
                out = self.step(image, f)
                yield out, as_bgr(image, out.frame)  # the image tracked, as the overlapped run hands it on
            return
        yield from self._overlapped(frames, token)

    def _still_current(self, token: object) -> None:
        """Raise when the run of ``token`` was superseded by :meth:`reset` or a newer run (they share the tracker:
        going on would mix two sources' tracks)."""
        if self._run is not token:
            raise SctmotError("this run() was superseded: reset() or a newer run() took over the Pipeline's tracker "
                              "(one Pipeline per source being tracked at once)")  # fmt: skip

    def _overlapped(
        self, frames: Iterable[tuple[int, np.ndarray]], token: object
    ) -> Iterator[tuple[FrameTracks, np.ndarray]]:
        """:meth:`frames` with a one-frame look-ahead: a worker thread reads and detects frame t+1 while this one
        tracks frame t and hands it on. A frame that fails to read or has the wrong size ends the run after the
        frame before it is handed on. The worker runs in the caller's torch grad/inference mode and threads."""
        from concurrent.futures import ThreadPoolExecutor

        import torch

        it = iter(frames)
        last_frame, last_image = self.frame, None
        grad, inference = torch.is_grad_enabled(), torch.is_inference_mode_enabled()

        def read_and_detect() -> tuple[int, np.ndarray, np.ndarray, np.ndarray] | None:
            nonlocal last_frame, last_image
            try:
                f, image = next(it)
            except StopIteration:
                return None
            f = last_frame + 1 if f is None else frame_number(f)
            if last_image is not None and np.may_share_memory(image, last_image):
                raise SctmotError(
                    f"frame {f}: the source handed back the previous frame's image buffer; the pipeline detects "
                    "frame t+1 while it tracks frame t, so each frame needs its own array (copy it, or set "
                    "overlap: false)"
                )
            last_frame, last_image = f, image
            image = as_bgr(image, f)
            # the caller's mode (entering inference_mode(False) would turn grad mode on)
            mode = torch.inference_mode() if inference else torch.set_grad_enabled(grad)
            with mode, self._detecting:
                return (f, image, *self.detector.detect(image))

        # the worker's torch threads are fixed when it starts: this thread's setting, not whatever a small model's
        # one-thread block (sctmot.threads) has set globally at the moment of its first op
        threads = torch.get_num_threads()
        with ThreadPoolExecutor(1, "sctmot-detect", torch.set_num_threads, (threads,)) as pool:
            ahead = pool.submit(read_and_detect)
            while (item := ahead.result()) is not None:  # a read or detection error surfaces here, in order
                f, image, boxes, scores = item
                self._check_size(image, f)
                self._still_current(token)
                ahead = pool.submit(read_and_detect)  # frame t+1, while frame t is tracked and handed on
                self._compensate(image)
                yield self._track(image, f, boxes, scores), image

    def _check_size(self, image: np.ndarray, frame: int) -> None:
        """Fix the video's frame size on its first frame (the tracker's image size); reject a frame of another."""
        size = (int(image.shape[1]), int(image.shape[0]))
        if self._size is None:
            self._size = size
            self.tracker.reset(size)
        elif size != self._size:
            raise SctmotError(f"frame {frame}: size {size[0]}x{size[1]} differs from the video's {self._size}")

    def _compensate(self, image: np.ndarray) -> None:
        """Warp the tracklets by the camera motion from the previous frame to ``image`` (when CMC is on)."""
        if self.cmc.config.method != "none":
            self.tracker.apply_camera_motion(self.cmc.estimate(image))

    def _track(self, image: np.ndarray, frame: int, boxes: np.ndarray, scores: np.ndarray) -> FrameTracks:
        """Everything after detection for one frame: embed the confident detections, update the tracker, mask the
        tracks out of CMC's next estimate, record TG-STFF's RoI history."""
        keep = scores >= self.config.min_score
        dets = file_precision(boxes[keep], scores[keep])
        embeds = None
        if self.appearance is not None:
            embeds = confident_embeddings(self.appearance, image, dets, self.tracker.config.high_thresh)
        tracks = self.tracker.update(dets, embeds, frame=frame)
        if self.cmc.config.method != "none":
            self.cmc.mask_boxes(tracks[:, :4])
        if self.roi_history is not None:
            self._record_history(tracks, self._size)
        self.frame = frame
        return FrameTracks(frame, tracks, self.tracker.coasting.copy(), dets)

    def _letterbox(self, image_size: tuple[int, int]) -> Any:
        from sctmot.models.detector import Letterbox

        return Letterbox.fit(image_size, tuple(self.detector.model.cfg.input_size))  # only our detector fuses

    def _priors(self, image_size: tuple[int, int]):
        """The tracker's forecast for the frame about to be detected, in the detector's input pixels (with the
        tracklets' RoI histories when the fusion reads them: only tracklets with T recorded frames are valid)."""
        import torch

        from sctmot.models.fusion import TrackPriors

        ids, centres, sizes = self.tracker.predict()
        lb = self._letterbox(image_size)
        pos, wh = centres * lb.scale + np.asarray(lb.pad), sizes * lb.scale  # (K, 2)
        if self.roi_history is not None:
            return self.roi_history.priors(ids, pos, wh)
        pos_t, wh_t = (torch.tensor(a, dtype=torch.float32)[None] for a in (pos, wh))  # (1, K, 2)
        return TrackPriors(pos_t, wh_t, torch.ones(pos_t.shape[:2], dtype=torch.bool), None,
                           tuple(self.detector.model.cfg.strides))  # fmt: skip

    def _record_history(self, tracks: np.ndarray, image_size: tuple[int, int]) -> None:
        """Eq. 12 for this frame: the detected tracks' boxes pooled on the neck maps just computed."""
        assert self.roi_history is not None
        seen = ~self.tracker.coasting
        lb = self._letterbox(image_size)
        self.roi_history.record(tracks[seen, 4].astype(np.int64), lb.to_input(tracks[seen, :4]))
        bank = self.tracker.bank
        self.roi_history.keep_only(bank.ids if bank is not None else np.zeros(0, np.int64))


def load_branch(weights: str | Path | None) -> Any:
    """The appearance branch of ``weights`` (path or bundled name), or ``None`` for none."""
    if weights is None:
        return None
    from sctmot.models.appearance import load_appearance

    return load_appearance(weights)


def tracker_config(config: TrackerConfig, appearance: Any) -> TrackerConfig:
    """``config`` with the appearance branch's posture temperature (what its bank pooling was trained with)."""
    if appearance is None:
        return config
    from dataclasses import replace

    return replace(config, posture_temperature=appearance.config.posture_temperature)


def detect_frames(detector: Any, source: Iterable[tuple[int, np.ndarray]], batch: int, min_score: float) -> MotTable:
    """Detections of every ``(frame, BGR image)`` of ``source`` as a MOT table (ids ``-1``, boxes xywh).

    Args:
        detector: our :class:`~sctmot.models.detector.Detector` (run on ``batch`` frames at a time) or any
            :class:`~sctmot.detectors.FrameDetector` (one frame at a time).
        source: ``(frame number, (H, W, 3) uint8 BGR)`` pairs.
        batch: frames per forward pass of our detector.
        min_score: detections scored below it are dropped.
    """
    from sctmot.models.detector import Detector

    frames: list[int] = []
    boxes: list[np.ndarray] = []
    scores: list[np.ndarray] = []
    pending: list[tuple[int, np.ndarray]] = []

    def add(f: int, xyxy: np.ndarray, sc: np.ndarray) -> None:
        keep = sc >= min_score
        xyxy = xyxy[keep].astype(np.float64)
        frames.extend([f] * int(keep.sum()))
        boxes.append(np.concatenate([xyxy[:, :2], xyxy[:, 2:] - xyxy[:, :2]], 1))  # (K, 4) xywh
        scores.append(sc[keep].astype(np.float64))

    def flush() -> None:
        for (f, _), d in zip(pending, detector.detect([img for _, img in pending]), strict=True):
            add(f, d.boxes.numpy(), d.scores.numpy())
        pending.clear()

    for f, img in source:
        if not isinstance(detector, Detector):
            add(f, *detector.detect(img))
            continue
        pending.append((f, img))
        if len(pending) == batch:
            flush()
    if pending:
        flush()
    if not frames:
        return MotTable.empty()
    return MotTable.from_arrays(frames, np.full(len(frames), -1), np.concatenate(boxes), np.concatenate(scores))


def detect_sequences(
    detector: Any,
    sources: list[MotSequenceSource],
    out_dir: str | Path,
    batch: int = 4,
    min_score: float = 0.05,
    progress: bool = True,
) -> tuple[int, int]:
    """Run ``detector`` on every frame of the MOT sequences ``sources`` and write ``out_dir/<SEQ>.txt`` (MOT det
    files, which ``sctmot track --detections`` reads); returns ``(detections, frames)``.

    Opening a :class:`~sctmot.io.frames.MotSequenceSource` checks its image folder, so a caller opens them
    before it builds (or exports) the detector.
    """
    from tqdm import tqdm

    total = sum(len(s) for s in sources)
    n_det = 0
    with tqdm(total=total, unit="frame", desc="detect", disable=not progress) as bar:
        for src in sources:
            name = src.sequence.name
            bar.set_postfix_str(name)
            table = detect_frames(detector, _counting(src, bar), batch, min_score)
            write_det(table, Path(out_dir) / f"{name}.txt")
            n_det += len(table)
    return n_det, total


def _counting(source: Iterable[tuple[int, np.ndarray]], bar) -> Iterable[tuple[int, np.ndarray]]:
    """``source`` advancing the progress bar per frame read."""
    for item in source:
        yield item
        bar.update(1)


def as_bgr(image: Any, frame: int) -> np.ndarray:
    """``image`` as the ``(H, W, 3)`` uint8 BGR array the detector takes: grey ``(H, W)`` or ``(H, W, 1)`` and BGRA
    ``(H, W, 4)`` are converted; anything else is one error naming the frame (a float image is not guessed at).

    Example:
        >>> as_bgr(np.zeros((4, 6), np.uint8), 1).shape
        (4, 6, 3)
    """
    import cv2

    if not isinstance(image, np.ndarray):
        raise SctmotError(f"frame {frame}: expected an image array (H, W, 3) uint8 BGR, got {type(image).__name__}")
    if image.dtype != np.uint8 or image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] not in (1, 3, 4)):
        raise SctmotError(
            f"frame {frame}: expected an (H, W, 3) uint8 BGR image (or grey, or BGRA), got shape {image.shape} "
            f"{image.dtype}" + (" (scale it to 0-255 and convert to uint8)" if image.dtype.kind == "f" else "")
        )
    if min(image.shape[:2]) < 1:
        raise SctmotError(f"frame {frame}: the image is empty, shape {image.shape}")
    if image.ndim == 2 or image.shape[2] == 1:
        return cv2.cvtColor(image.reshape(image.shape[:2]), cv2.COLOR_GRAY2BGR)
    return cv2.cvtColor(image, cv2.COLOR_BGRA2BGR) if image.shape[2] == 4 else image


def _frame_pairs(source: Any) -> Iterable[tuple[int | None, Any]]:
    """``(frame, image)`` pairs of a :meth:`Pipeline.run` source: a path or camera index is opened; an iterable may
    hold ``(frame, image)`` pairs or bare images (numbered on from the last frame). Anything else is a TypeError
    naming ``source`` (a bool is no camera, bytes are no path, one array is no video)."""
    if isinstance(source, bool) or isinstance(source, bytes | float | np.ndarray) or source is None:
        raise TypeError(f"run(source): a video, image folder, MOT sequence, camera index or an iterable of frames, "
                        f"got {type(source).__name__}")  # fmt: skip
    if isinstance(source, str | numbers.Integral | os.PathLike):  # a NumPy integer is a camera index too
        return open_frames(source)
    if not isinstance(source, Iterable):
        raise TypeError(f"run(source): expected a path, a camera index or an iterable of frames, got "
                        f"{type(source).__name__}")  # fmt: skip
    return (_frame_pair(item) for item in source)


def _frame_pair(item: Any) -> tuple[int | None, Any]:
    if isinstance(item, np.ndarray):
        return None, item
    if isinstance(item, tuple | list) and len(item) == 2:
        return item[0], item[1]
    raise TypeError(f"run(source): each item must be an image or a (frame, image) pair, got {type(item).__name__}")


def resolve_sources(items: Iterable[str | Path]) -> list[tuple[str, FrameSource]]:
    """``(name, frame source)`` for every SOURCE: a video file, an image folder, a MOT sequence folder, or a root
    of MOT sequences (each sequence one source). Names are sequence names, video stems or folder names; two
    sources with one name are an error (their results would overwrite each other).
    """
    out: list[tuple[str, FrameSource]] = []
    for item in items:
        path = Path(item)
        if path.is_dir() and not (path / "seqinfo.ini").is_file() and any(path.glob("*/seqinfo.ini")):
            from sctmot.io.mot import discover_sequences

            out += [(s.name, MotSequenceSource(s.path)) for s in discover_sequences(path)]
        else:
            src = open_frames(path)
            name = (
                src.sequence.name
                if isinstance(src, MotSequenceSource)
                else (path.stem if path.is_file() else path.resolve().name)  # "." names the folder it is
            )
            out.append((name, src))
    names = [n for n, _ in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise SctmotError(f"two sources would write the same results file: {', '.join(dup)}")
    if not out:
        raise SctmotError("no source given: pass a video, an image folder or a MOT sequence (root)")
    return out


@dataclass
class TrackSummary:
    """What :func:`track_source` did: frames, seconds, tracks (distinct ids) and the files written."""

    name: str
    frames: int
    seconds: float
    tracks: int
    results: Path
    video: Path | None = None
    skipped: int = 0

    @property
    def fps(self) -> float:
        return self.frames / max(self.seconds, 1e-9)


def track_source(
    pipe: Pipeline,
    source: FrameSource,
    name: str,
    out_dir: str | Path,
    save_video: bool = False,
    progress: bool = True,
    on_frame: Callable[[FrameTracks, np.ndarray], None] | None = None,
) -> TrackSummary:
    """Run ``pipe`` over ``source`` and write ``out_dir/<name>.txt`` (MOT results) and, with ``save_video``,
    ``out_dir/<name>.mp4`` (:class:`~sctmot.viz.annotate.TrackVideoWriter`).

    Both files are written frame by frame: when the run is interrupted (Ctrl-C) or fails mid-video, they hold the
    frames done. The progress bar shows the pipeline's frame rate. ``on_frame`` is called after each frame with
    its result and its image (annotated when the video is written).
    """
    import time

    from tqdm import tqdm

    from sctmot.io.mot import ResultsWriter

    out_dir = Path(out_dir)
    results, video_path = _source_outputs(out_dir, name, save_video)
    video = None
    ids: set[int] = set()
    frames, start = 0, time.perf_counter()
    with (
        ResultsWriter(results) as writer,
        tqdm(total=len(source) or None, desc=name, unit="frame", disable=not progress) as bar,
    ):
        try:
            for out, image in pipe.frames(source):
                writer.write(out.table())
                ids.update(out.tracks[:, 4].astype(int).tolist())
                frames += 1
                fps = frames / max(time.perf_counter() - start, 1e-9)
                if video_path is not None:
                    if video is None:
                        from sctmot.viz.annotate import TrackVideoWriter

                        video = TrackVideoWriter(video_path, (image.shape[1], image.shape[0]), _source_fps(source))
                    image = video.write(image, out, fps)
                if on_frame is not None:
                    on_frame(out, image)
                bar.update(1)
                bar.set_postfix(tracks=len(ids), refresh=False)
        finally:
            if video is not None:
                video.close()
    took = time.perf_counter() - start
    return TrackSummary(name, frames, took, len(ids), results, video_path, getattr(source, "skipped", 0))


def _source_fps(source: FrameSource) -> float:
    """The source's frame rate: the video's, the sequence's ``frameRate``, else 30."""
    fps = getattr(source, "fps", None)
    if fps is None and isinstance(source, MotSequenceSource):
        fps = source.sequence.info.frame_rate
    return float(fps or 30.0)


@dataclass
class TrackReport:
    """What :func:`run_track` did, per source (live) or in total (public detections); ``failed``: ``(name, one-line
    reason)`` of each source that failed while tracked by a worker (``--workers N``, ``--engine ray``)."""

    out: Path
    live: list[TrackSummary] = field(default_factory=list)
    public_sequences: int = 0
    public_frames: int = 0
    predictor: str = ""
    failed: list[tuple[str, str]] = field(default_factory=list)
    #: Sequences tracked on detections without frames to read, and the configured parts that need them
    #: (``CMC``, ``appearance``) which they therefore ran without.
    frameless: int = 0
    unused: tuple[str, ...] = ()

    def format(self) -> str:
        """The closing line(s) of ``sctmot track``."""
        lines = [
            f"{s.name}: {s.frames} frames, {s.fps:.1f} fps, {s.tracks} tracks -> {s.results}"
            + (f", {s.video}" if s.video else "")
            + (f" ({s.skipped} corrupt frame(s) skipped)" if s.skipped else "")
            for s in self.live
        ]
        lines += [f"{name}: failed: {reason}" for name, reason in self.failed]
        if self.public_sequences:
            lines.append(
                f"tracked {self.public_sequences} sequence(s) on their detections, {self.public_frames} frames"
            )
        if self.frameless and self.unused:
            lines.append(f"note: {self.frameless} sequence(s) have no frames, so they were tracked without "
                         f"{' and '.join(self.unused)}, which read the images")  # fmt: skip
        frames = sum(s.frames for s in self.live) + self.public_frames
        lines.append(f"tracked {len(self.live) + self.public_sequences} source(s), {frames} frames, "
                     f"predictor {self.predictor}; results in {self.out}"
                     + (f"; {len(self.failed)} source(s) failed" if self.failed else ""))  # fmt: skip
        return "\n".join(lines)


def run_track(
    items: list[str | Path],
    out_dir: str | Path,
    config: PipelineConfig | None = None,
    detections: str | Path | None = None,
    save_video: bool = False,
    split: str = "all",
    progress: bool = True,
    workers: int = 1,
    engine: str = "local",
    address: str | None = None,
) -> TrackReport:
    """``sctmot track``: every source tracked live (detector + tracker) or, with ``detections`` (a folder of
    ``<SEQ>.txt`` files, or ``"public"`` for each sequence's ``det/det.txt``), on given detections.

    Without ``detections``, a MOT sequence that has no images (ground-truth-only data such as the UAVSwarm
    annotations) is tracked on its own ``det/det.txt``. Every input is checked before the first frame is read.

    ``workers`` > 1 tracks up to that many sources at once in a process pool, ``engine="ray"`` as one Ray task per
    source (on the cluster at ``address``, else on a local instance of ``workers`` CPUs; :mod:`sctmot.parallel`);
    each worker runs torch on ``config.threads`` threads (1 when 0) and the files are those of one worker with as
    many threads (``workers=1``, ``threads=1`` by default), byte for byte. A source that fails while tracked is
    listed in ``TrackReport.failed`` and the others go on, with one worker too; a run of one source raises its
    failure.
    """
    from sctmot.export import runtime
    from sctmot.io.mot import Sequence as MotSequence
    from sctmot.io.mot import discover_sequences, read_sequence_detections
    from sctmot.io.report import check_output_dir, resolved_inputs
    from sctmot.io.splits import select_split
    from sctmot.tracking.sequence import track_sequences
    from sctmot.tracking.tracker import shared_predictor

    cfg = config or PipelineConfig()
    if not items:
        raise SctmotError("no source given: pass a video, an image folder or a MOT sequence (root)")
    _check_workers(workers, engine, cfg.threads)
    shared_predictor(cfg.tracker.predictor, cfg.tracker.weights)  # a bad predictor or weights file fails first
    seq_items = [Path(i) for i in items if Path(i).is_dir() and _is_mot(Path(i))]
    other = [i for i in items if Path(i) not in seq_items]
    if split != "all" and not seq_items:
        raise SctmotError(f"--split {split} selects MOT sequences by name; none of the sources is a sequence or a "
                          f"root of them ({other[0]})")  # fmt: skip
    seqs: list[MotSequence] = [s for root in seq_items for s in select_split(discover_sequences(root), split)]
    if detections is not None:
        if other:
            raise SctmotError(f"--detections tracks MOT sequences only; not one: {other[0]}")
        det_dir = None if str(detections) == "public" else Path(detections)
        public, live_seqs = seqs, []
    else:
        det_dir = None
        public = [s for s in seqs if not s.has_images]
        live_seqs = [s for s in seqs if s.has_images]
    dets = read_sequence_detections(public, det_dir)
    sources = resolve_sources([*(s.path for s in live_seqs), *other]) if live_seqs or other else []
    out_dir = check_output_dir(out_dir)
    inputs = resolved_inputs(_input_files(public, det_dir, sources))
    for seq in public:
        _source_outputs(out_dir, seq.name, False, inputs)
    for name, _ in sources:
        _source_outputs(out_dir, name, save_video, inputs)
    onnx = runtime.uses_onnx(cfg.backend)  # after the inputs: a first use exports the branch (seconds)
    branch = runtime.onnx_appearance(cfg.appearance) if onnx else load_branch(cfg.appearance)
    report = TrackReport(out_dir, predictor=cfg.tracker.predictor)
    report.frameless = sum(not s.has_images for s in public)
    wanted = {"CMC": cfg.cmc is not None and cfg.cmc.method != "none", "appearance": branch is not None}
    report.unused = tuple(k for k, on in wanted.items() if on)
    if workers > 1 or engine == "ray":
        if sources:  # the detector is checked here (and its ONNX export cached) before a worker starts
            Pipeline(cfg, appearance=branch)
        if public and onnx:
            runtime.onnx_predictor(tracker_config(cfg.tracker, branch))
        _track_in_workers(report, cfg, public, dets, sources, save_video, workers, engine, address, progress)
        return report
    if public:
        tracker_cfg = tracker_config(cfg.tracker, branch)
        predictor = runtime.onnx_predictor(tracker_cfg) if onnx else None
        report.public_frames = track_sequences(public, dets, tracker_cfg, out_dir, progress, cfg.cmc, branch, predictor)
        report.public_sequences = len(public)
    if sources:
        from sctmot.parallel import one_line

        pipe = Pipeline(cfg, appearance=branch)
        for name, src in sources:
            try:
                report.live.append(track_source(pipe, src, name, out_dir, save_video, progress))
            except Exception as exc:  # as the workers do: one source's failure does not stop the others
                if len(sources) == 1 and not public:  # nothing else in this run: its error is the run's
                    raise
                report.failed.append((name, one_line(exc)))
    return report


def _source_outputs(
    out_dir: Path, name: str, save_video: bool, inputs: frozenset[Path] = frozenset()
) -> tuple[Path, Path | None]:
    """``out_dir/<name>.txt`` and, with ``save_video``, ``<name>.mp4``, each checked writable (not a folder, the
    folder writable) and not one of the run's ``inputs`` (resolved paths: a video, a detection file) before the
    first frame."""
    from sctmot.io.report import check_not_an_input, check_output_file

    paths = [("--out", out_dir / f"{name}.txt")] + ([("--save-video", out_dir / f"{name}.mp4")] if save_video else [])
    for flag, path in paths:
        check_output_file(path, flag)
        check_not_an_input(path, flag, inputs)
    return paths[0][1], paths[1][1] if save_video else None


def _input_files(public: list[Any], det_dir: Path | None, sources: list[tuple[str, FrameSource]]) -> list[Path]:
    """The files a track run reads: video sources, the detection files and the sequences' own det/gt files."""
    files = [src.path for _, src in sources if src.path.is_file()]
    for seq in public:
        files += [seq.path / "det" / "det.txt", seq.path / "gt" / "gt.txt"]
        if det_dir is not None:
            files.append(det_dir / f"{seq.name}.txt")
    return files


def _check_workers(workers: int, engine: str, threads: int) -> None:
    """``run_track``'s ``workers`` (>= 1) and ``engine`` (``local``, ``ray``: installed), before any work; a local
    pool's fork server is started here, to import what the workers need while the inputs are checked."""
    from sctmot.parallel import ENGINES, require_ray

    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise SctmotError(f"--workers {workers}: must be a whole number >= 1")
    if engine not in ENGINES:
        raise SctmotError(f"--engine {engine}: must be one of {', '.join(ENGINES)}")
    if engine == "ray":
        require_ray()
    elif workers > 1:
        from sctmot.parallel import warm_up, worker_threads

        warm_up(worker_threads(threads))  # the workers' imports run beside this process's checks


def _track_in_workers(
    report: TrackReport,
    cfg: PipelineConfig,
    public: list[Sequence],
    dets: dict[str, MotTable],
    sources: list[tuple[str, FrameSource]],
    save_video: bool,
    workers: int,
    engine: str,
    address: str | None,
    progress: bool,
) -> None:
    """``run_track``'s sources, one job each, on ``engine``; each worker pins its CPU threads to ``cfg.threads``
    (1 when 0). Fills ``report`` in the serial run's order; failures go to ``report.failed``."""
    from dataclasses import replace

    from sctmot.parallel import SourceJob, WorkerSetup, track_all, worker_threads

    jobs = [SourceJob(s.name, sequence=s, detections=dets[s.name]) for s in public]
    jobs += [SourceJob(name, source=src) for name, src in sources]
    setup = WorkerSetup(replace(cfg, threads=worker_threads(cfg.threads)), report.out, save_video)
    for job, res in zip(jobs, track_all(jobs, setup, workers, engine, address, progress), strict=True):
        if res.error is not None:
            report.failed.append((job.name, res.error))
        elif job.source is not None:
            report.live.append(res.summary)
        else:
            report.public_sequences += 1
            report.public_frames += res.frames


def _is_mot(path: Path) -> bool:
    """A MOT sequence folder or a folder of them."""
    return (path / "seqinfo.ini").is_file() or any(path.glob("*/seqinfo.ini"))
