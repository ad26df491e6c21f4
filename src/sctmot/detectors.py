"""Detectors the pipeline can run, behind one interface: bring your own.

A frame detector maps one ``(H, W, 3)`` uint8 BGR frame to ``(boxes (N, 4) x1, y1, x2, y2, scores (N,))`` in
the frame's pixels, as float64 NumPy arrays, every detection the model keeps (score cut: the model's own)::

    detect(image, priors=None) -> (boxes, scores)
    uses_priors  True when the detector's fusion hook reads the tracker's priors (then ``priors`` is passed)

Registered in :data:`DETECTORS` (``build_detector`` picks by the spec):

- ``sctmot``: our YOLOX-style detector from a weights file or bundled name (the only one with the fusion hook:
  TG-STFF and IMA need its feature maps);
- ``onnx``: any detector exported to ONNX with YOLO-style output, run by onnxruntime (``pip install
  'sctmot[export]'``): ``(1, A, 5 + C)`` boxes + objectness + classes (YOLOX, YOLOv5, our own export) or
  ``(1, 4 + C, A)`` boxes + classes (YOLOv8 and later);
- ``ultralytics``: a ``.pt`` model of the ultralytics package, when it is installed (imported only then; the
  weights file must be local, nothing is downloaded);
- a Python callable ``fn(image) -> (boxes, scores)`` or ``-> (N, 5)``: :class:`CallableDetector`;
- any other object with ``detect(image)``: run as ``CallableDetector(obj.detect)`` (``uses_priors`` must be
  missing or False: only our detector reads track priors).

What a callable or a user's detector returns is checked on every frame (:func:`detector_output`).

Example:
    >>> import numpy as np
    >>> fn = lambda img: np.array([[10.0, 10, 20, 20, 0.9]])
    >>> boxes, scores = CallableDetector(fn).detect(np.zeros((48, 64, 3), np.uint8))
    >>> boxes.tolist(), scores.tolist()
    ([[10.0, 10.0, 20.0, 20.0]], [0.9])
    >>> detector_kind("runs/yolo.onnx"), detector_kind("detector-nano-synthswarm")
    ('onnx', 'sctmot')
"""

from __future__ import annotations

import json
import math
import numbers
import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from sctmot.boxes import real_array
from sctmot.errors import SctmotError
from sctmot.registry import Registry
from sctmot.threads import ort_session_options

__all__ = [
    "DETECTORS",
    "CallableDetector",
    "FrameDetector",
    "OnnxDetector",
    "SctmotDetector",
    "UltralyticsDetector",
    "build_detector",
    "detector_kind",
    "detector_output",
]


@runtime_checkable
class FrameDetector(Protocol):
    """What the pipeline needs of a detector (see the module docstring)."""

    uses_priors: bool

    def detect(self, image: np.ndarray, priors: Any = None) -> tuple[np.ndarray, np.ndarray]: ...


DETECTORS: Registry = Registry("detector")


def _arrays(boxes: Any, scores: Any) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(boxes, np.float64).reshape(-1, 4), np.asarray(scores, np.float64).reshape(-1)


#: What :func:`detector_output` takes, for its error message.
_EXPECTED = "expected (boxes (N, 4), scores (N,)) or (N, 5) rows"


def _described(x: Any, arr: np.ndarray | None) -> str:
    """``x`` in an error message: its shape when it is numbers, else its type."""
    if arr is not None:
        return f"an array of shape {arr.shape}"
    if isinstance(x, (tuple, list)):
        return f"a {type(x).__name__} of {len(x)}"
    return "None" if x is None else f"a {type(x).__name__}"


def detector_output(out: Any) -> tuple[np.ndarray, np.ndarray]:
    """Boxes ``(N, 4)`` and scores ``(N,)`` of what a user's detector returned for one frame, else one
    :class:`SctmotError` saying what it returned.

    ``out`` is ``(boxes (N, 4), scores (N,) or (N, 1))`` (a tuple or list of two) or ``(N, >= 5)`` rows ``[x1,
    y1, x2, y2, score, ...]`` (columns after the score, such as a class, are ignored); each a list,
    tuple, NumPy array or torch tensor (detached and moved to the CPU). An empty result is no detection.

    Example:
        >>> detector_output(([[0, 0, 4, 4]], [0.9]))
        (array([[0., 0., 4., 4.]]), array([0.9]))
        >>> detector_output({"boxes": []})
        Traceback (most recent call last):
        ...
        sctmot.errors.SctmotError: the detector returned a dict, expected (boxes (N, 4), scores (N,)) or (N, 5) rows
    """
    if isinstance(out, (tuple, list)) and len(out) == 2:
        boxes, scores = real_array(out[0]), real_array(out[1])
        two_rows = (
            boxes is not None and scores is not None and boxes.shape == scores.shape and boxes.shape in ((5,), (6,))
        )
        if not two_rows:  # (boxes, scores)
            if boxes is not None and scores is not None:
                if boxes.size == 0 and scores.size == 0:
                    return np.zeros((0, 4)), np.zeros(0)
                if boxes.ndim == 2 and boxes.shape[1] == 4 and scores.size == len(boxes) and scores.ndim <= 2:
                    return _arrays(boxes, scores.reshape(-1))  # (N,) or a column (N, 1)
            got = f"boxes: {_described(out[0], boxes)}, scores: {_described(out[1], scores)}"
            raise SctmotError(f"the detector returned {got}, {_EXPECTED}")
    rows = real_array(out)
    if rows is not None and rows.size == 0:
        return np.zeros((0, 4)), np.zeros(0)
    if rows is None or rows.ndim != 2 or rows.shape[1] < 5:  # columns after the score (class, ...) are ignored
        raise SctmotError(f"the detector returned {_described(out, rows)}, {_EXPECTED}")
    return _arrays(rows[:, :4], rows[:, 4])


@DETECTORS.register("sctmot")
class SctmotDetector:
    """Our detector (:class:`~sctmot.models.detector.Detector`) from weights or an already built model.

    Args:
        weights: a weights file or bundled name (ignored when ``model`` is given).
        input_size: the network input ``(W, H)`` (default: the weights' own).
        model: an already built detector.
        fusion: swap the weights' fusion hook (``none``, ``tgstff``, ``ima``; ``None``: keep it). For a bundled
            detector with a bundled trained variant (``detector-nano-synthswarm-tgstff``, ``-ima``) that variant
            is loaded (:func:`~sctmot.models.detector.weights.trained_fusion`).
    """

    def __init__(
        self,
        weights: str | Path = "detector-nano-synthswarm",
        input_size: tuple[int, int] | None = None,
        model=None,
        fusion: str | None = None,
    ) -> None:
        from sctmot.models.detector import load_detector
        from sctmot.models.detector.weights import trained_fusion

        hook = "identity" if fusion == "none" else fusion
        if model is None:
            model = load_detector(trained_fusion(weights, fusion), input_size=input_size, fusion=hook)
            model = model.fuse_for_inference()
        self.model = model

    @property
    def uses_priors(self) -> bool:
        return bool(getattr(self.model.fusion, "uses_priors", False))

    def detect(self, image: np.ndarray, priors: Any = None) -> tuple[np.ndarray, np.ndarray]:
        d = self.model.detect([image], priors)[0]
        return _arrays(d.boxes.numpy(), d.scores.numpy())


class CallableDetector:
    """A Python function as a detector: ``fn(image) -> (boxes (N, 4), scores (N,))`` or ``-> (N, 5)``, its output
    checked on every frame (:func:`detector_output`). :func:`build_detector` also runs a user's detector object
    through it, as ``CallableDetector(obj.detect)``."""

    uses_priors = False

    def __init__(self, fn: Callable[[np.ndarray], Any]) -> None:
        self.fn = fn

    def detect(self, image: np.ndarray, priors: Any = None) -> tuple[np.ndarray, np.ndarray]:
        return detector_output(self.fn(image))


def _is_number(v: Any) -> bool:
    """A finite real number (a NumPy one too), not a bool."""
    return isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_)) and math.isfinite(v)


def _is_whole(v: Any, least: int) -> bool:
    """A whole number (:func:`_is_number`) >= ``least``."""
    return _is_number(v) and v == int(v) and v >= least


#: The fields of an ONNX file's ``sctmot`` metadata that :class:`OnnxDetector` reads: (check, what it must be).
_META_FIELDS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "input_size": (lambda v: isinstance(v, list) and len(v) == 2 and all(_is_whole(x, 1) for x in v),
                   "[W, H], two whole numbers >= 1"),
    "rgb": (lambda v: isinstance(v, bool), "true or false"),
    "scale": (lambda v: _is_number(v) and v > 0, "a number > 0"),
    "pad_value": (lambda v: _is_whole(v, 0) and v <= 255, "a whole number in [0, 255]"),
    "conf_thresh": (lambda v: _is_number(v) and 0 <= v <= 1, "a number in [0, 1]"),
    "nms_iou": (lambda v: _is_number(v) and 0 <= v <= 1, "a number in [0, 1]"),
    "pre_nms": (lambda v: _is_whole(v, 1), "a whole number >= 1"),
    "max_det": (lambda v: _is_whole(v, 1), "a whole number >= 1"),
}  # fmt: skip


def sctmot_metadata(path: Path, text: str) -> dict[str, Any]:
    """The ``sctmot`` metadata ``text`` of the ONNX file ``path`` as a mapping, else one :class:`SctmotError`
    naming the file (what each field must be is the reader's to check)."""
    try:
        meta = json.loads(text)
    except ValueError as exc:
        raise SctmotError(f"{path}: its sctmot metadata is not valid (not JSON: {exc})") from None
    if not isinstance(meta, dict):
        raise SctmotError(f"{path}: its sctmot metadata is not valid (a JSON {type(meta).__name__}, not an object)")
    return meta


def _onnx_metadata(path: Path, text: str) -> dict[str, Any]:
    """The ``sctmot`` metadata ``text`` of the ONNX detector ``path``, each field it has of its type, else one
    :class:`SctmotError` naming the file and the field."""
    meta = sctmot_metadata(path, text)
    for name, (ok, what) in _META_FIELDS.items():
        if name in meta and not ok(meta[name]):
            raise SctmotError(f"{path}: its sctmot metadata is not valid ({name} = {meta[name]!r} must be {what})")
    return meta


@DETECTORS.register("onnx")
class OnnxDetector:
    """A YOLO-style ONNX detector run by onnxruntime (CPU), with letterbox pre- and NMS post-processing.

    Files written by :func:`sctmot.export.onnx.export_detector` carry their settings in the metadata; for other
    files the arguments apply (YOLO defaults: RGB input scaled to ``[0, 1]``).

    Output rows with a NaN or infinite value, and boxes kept by ``conf_thresh`` with a width or height <= 0, are
    dropped, with one warning per detector naming the file; a model whose every output on a blank image is NaN or
    infinite is refused when loaded.

    Args:
        path: the ``.onnx`` file.
        conf_thresh: candidates scored below are dropped before NMS.
        nms_iou: class-agnostic NMS IoU.
        threads: onnxruntime intra-op threads (0: its default).
        input_size: the network input ``(W, H)``, multiples of 32: needed for a model whose height and width are
            not fixed (exported with dynamic axes); for a fixed one it must be that size (``None``: the file's).
    """

    uses_priors = False

    def __init__(
        self,
        path: str | Path,
        conf_thresh: float = 0.01,
        nms_iou: float = 0.45,
        threads: int = 0,
        input_size: tuple[int, int] | None = None,
    ) -> None:
        try:
            import onnxruntime as ort
        except ImportError:
            raise SctmotError("ONNX detectors need onnxruntime: pip install 'sctmot[export]'") from None
        self.path = Path(path)
        if not self.path.is_file():
            raise SctmotError(f"{self.path}: no such ONNX file")
        if input_size is not None and not (
            isinstance(input_size, (tuple, list)) and len(input_size) == 2
            and all(_is_whole(v, 32) and v % 32 == 0 for v in input_size)
        ):  # fmt: skip
            raise SctmotError(f"{self.path}: input_size = {input_size!r} must be (W, H), positive multiples of 32")
        try:
            self.session = ort.InferenceSession(
                str(self.path), ort_session_options(threads), providers=["CPUExecutionProvider"]
            )
        except Exception as exc:  # onnxruntime raises its own types for corrupt or unsupported graphs
            raise SctmotError(f"{self.path}: not a usable ONNX model ({str(exc).splitlines()[0]})") from None
        inputs = self.session.get_inputs()
        inp = inputs[0]
        shape = inp.shape  # (1, 3, H, W); symbolic sides need an explicit size
        fixed = [d for d, want in zip(shape, (1, 3), strict=False) if isinstance(d, int) and d != want]
        if len(inputs) != 1 or inp.type != "tensor(float)" or len(shape) != 4 or fixed:  # symbolic sides pass
            got = ", ".join(f"{i.name} {i.type} {i.shape}" for i in inputs)
            raise SctmotError(f"{self.path}: expected one float32 image input (1, 3, H, W), got {got}")
        meta = _onnx_metadata(self.path, self.session.get_modelmeta().custom_metadata_map.get("sctmot", "{}"))
        own = (shape[3], shape[2]) if isinstance(shape[2], int) and isinstance(shape[3], int) else None
        if input_size is not None and own is not None and tuple(input_size) != own:
            raise SctmotError(f"{self.path}: the model's input size is fixed at {own[0]}x{own[1]}; input_size "
                              f"(--input) {input_size[0]}x{input_size[1]} differs")  # fmt: skip
        size = input_size or meta.get("input_size") or own
        if size is None:
            raise SctmotError(f"{self.path}: the model's input size is not fixed: give one (--input WxH, or "
                              "input_size=(W, H)), or export it with a static shape")  # fmt: skip
        self.input_name, self.input_size = inp.name, (int(size[0]), int(size[1]))
        self.rgb, self.scale = bool(meta.get("rgb", True)), float(meta.get("scale", 1 / 255))
        self.pad_value = int(meta.get("pad_value", 114))
        self.conf_thresh = float(meta.get("conf_thresh", conf_thresh))
        self.nms_iou = float(meta.get("nms_iou", nms_iou))
        self.pre_nms, self.max_det = int(meta.get("pre_nms", 1000)), int(meta.get("max_det", 300))
        self._warned = False
        lb, rows = self._output(np.full((self.input_size[1], self.input_size[0], 3), self.pad_value, np.uint8))
        if len(rows) and not np.isfinite(rows).all(1).any():
            raise SctmotError(f"{self.path}: every output row of the model is NaN or infinite (on a blank image)")
        self._select(lb, rows)

    def detect(self, image: np.ndarray, priors: Any = None) -> tuple[np.ndarray, np.ndarray]:
        return self._select(*self._output(image))

    def _output(self, image: np.ndarray) -> tuple[Any, np.ndarray]:
        """The letterbox of ``image`` and the model's ``(A, 5 + C)`` output rows for it (cx, cy, w, h, objectness,
        class scores; the YOLOv8 layout gets an objectness column of ones)."""
        from sctmot.models.detector.postprocess import Letterbox

        lb = Letterbox.fit((image.shape[1], image.shape[0]), self.input_size)
        x = lb.apply(image)[..., ::-1] if self.rgb else lb.apply(image)
        x = np.ascontiguousarray(x.transpose(2, 0, 1)[None], np.float32) * np.float32(self.scale)
        try:
            out = np.asarray(self.session.run(None, {self.input_name: x})[0], np.float32)  # (1, A, 5+C) | (1, 4+C, A)
        except Exception as exc:  # onnxruntime's own error types: a graph that does not run on this input
            raise SctmotError(f"{self.path}: the model failed on a frame ({str(exc).splitlines()[0]})") from None
        if out.ndim != 3 or out.shape[0] != 1 or min(out.shape[1:]) < 5:
            raise SctmotError(f"{self.path}: expected a (1, A, 5 + C) or (1, 4 + C, A) output, got {out.shape}")
        if out.shape[1] < out.shape[2]:  # YOLOv8 layout: (1, 4 + C, A), no objectness
            rows = out[0].T
            return lb, np.concatenate([rows[:, :4], np.ones((len(rows), 1), np.float32), rows[:, 4:]], 1)
        return lb, out[0]

    def _select(self, lb: Any, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The detections of output ``rows`` (score cut, NMS) in the frame's pixels; rows with a NaN or infinite
        value, and empty boxes that pass the score cut, are dropped (one warning per detector)."""
        import torch

        from sctmot.models.detector.boxes import cxcywh_to_xyxy
        from sctmot.models.detector.postprocess import select

        finite = np.isfinite(rows).all(1)
        rows = rows[finite]
        scores = rows[:, 4] * (rows[:, 5:].max(1) if rows.shape[1] > 5 else 1.0)
        empty = ((rows[:, 2] <= 0) | (rows[:, 3] <= 0)) & (scores > self.conf_thresh)
        if (not finite.all() or empty.any()) and not self._warned:
            self._warned = True
            counts = {"rows with NaN or infinite values": int((~finite).sum()), "boxes of width or height <= 0":
                      int(empty.sum())}  # fmt: skip
            what = " and ".join(f"{n} {name}" for name, n in counts.items() if n)
            warnings.warn(f"{self.path}: the model output {what}; they are dropped (shown once)", stacklevel=2)
        rows, scores = rows[~empty], np.ascontiguousarray(scores[~empty])
        t = torch.from_numpy(np.ascontiguousarray(rows[None, :, :4]))
        det = select(cxcywh_to_xyxy(t), torch.from_numpy(scores[None]), torch.zeros((1, len(scores)), dtype=torch.long),
                     self.conf_thresh, self.nms_iou, self.max_det, self.pre_nms)[0]  # fmt: skip
        return _arrays(lb.to_original(det.boxes.numpy()), det.scores.numpy())


@DETECTORS.register("ultralytics")
class UltralyticsDetector:
    """An ultralytics model (``.pt``) when the package is installed; every class counts as a UAV.

    Args:
        path: a local weights file (nothing is downloaded).
        conf_thresh: the model's confidence threshold.
    """

    uses_priors = False

    def __init__(self, path: str | Path, conf_thresh: float = 0.01) -> None:
        try:
            from ultralytics import YOLO
        except ImportError:
            raise SctmotError("ultralytics detectors need the ultralytics package: pip install ultralytics") from None
        self.path = Path(path)
        if not self.path.is_file():
            raise SctmotError(f"{self.path}: no such weights file (ultralytics models are not downloaded here)")
        self.model, self.conf_thresh = YOLO(str(self.path)), conf_thresh

    def detect(self, image: np.ndarray, priors: Any = None) -> tuple[np.ndarray, np.ndarray]:
        r = self.model(image, conf=self.conf_thresh, verbose=False)[0].boxes
        return _arrays(r.xyxy.cpu().numpy(), r.conf.cpu().numpy())


def detector_kind(spec: str | os.PathLike) -> str:
    """The registry name a ``--detector`` spec means: ``.onnx`` files are ``onnx``, ``.pt`` files ``ultralytics``,
    anything else (a weights file or a bundled name) ``sctmot``; a spec that is no path or name is a TypeError
    naming ``detector``."""
    if not isinstance(spec, (str, os.PathLike)):
        raise TypeError(
            f"detector must be a weights path or bundled name, an .onnx/.pt file, a FrameDetector or a callable, "
            f"got {type(spec).__name__}"
        )
    suffix = Path(spec).suffix.lower()
    return {".onnx": "onnx", ".pt": "ultralytics"}.get(suffix, "sctmot")


def build_detector(
    spec: str | os.PathLike | Callable | Any, input_size: tuple[int, int] | None = None, fusion: str | None = None
) -> FrameDetector:
    """A frame detector from a ``--detector`` spec (:func:`detector_kind`), a built detector or a callable.

    Our detectors (:class:`SctmotDetector`, :class:`OnnxDetector`, ...) are used as they are. Any other object with
    ``detect(image)`` (a :class:`FrameDetector`; ``uses_priors`` may be missing, which means False) and any
    callable ``fn(image)`` become a :class:`CallableDetector`, whose output is checked on every frame.

    ``input_size`` applies to our detector loaded from weights and to an ``.onnx`` file whose input size is not
    fixed (or is fixed at that size); ``fusion`` (the fusion hook of our weights, :class:`SctmotDetector`) to our
    weights only.

    Raises:
        TypeError: ``spec`` is none of these, or a detector of the user's whose ``uses_priors`` is True (only our
            detector's fusion hook reads the tracker's priors).
        SctmotError: ``input_size`` or ``fusion`` given for a detector that cannot take it, or a file that cannot
            be loaded.
    """
    from sctmot.models.detector import Detector

    if fusion not in (None, "none") and (not isinstance(spec, (str, os.PathLike)) or detector_kind(spec) != "sctmot"):
        raise SctmotError(f"--fusion {fusion}: only our detector's weights have a fusion hook (got {spec!r})")
    if isinstance(spec, Detector):
        return SctmotDetector(model=spec)
    if isinstance(spec, (SctmotDetector, OnnxDetector, UltralyticsDetector, CallableDetector)):
        return spec
    if callable(getattr(spec, "detect", None)):
        if getattr(spec, "uses_priors", False):
            raise TypeError(
                f"detector {type(spec).__name__} has uses_priors = True: only sctmot's own detector reads the "
                "tracker's priors (give a detector with uses_priors = False, or our weights)"
            )
        return CallableDetector(spec.detect)
    if callable(spec):
        return CallableDetector(spec)
    kind = detector_kind(spec)
    if kind == "sctmot":
        return DETECTORS.build(kind, weights=spec, input_size=input_size, fusion=fusion)
    if kind == "onnx":
        return DETECTORS.build(kind, path=spec, input_size=input_size)
    if input_size is not None:
        raise SctmotError(
            f"--input {input_size[0]}x{input_size[1]}: only our detector's weights and ONNX files take another input "
            f"size; {spec} ({kind}) runs at its own"
        )
    return DETECTORS.build(kind, path=spec)
