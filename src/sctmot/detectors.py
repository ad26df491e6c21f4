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
- a Python callable ``fn(image) -> (boxes, scores)`` or ``-> (N, 5)``: :class:`CallableDetector`.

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
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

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
]


@runtime_checkable
class FrameDetector(Protocol):
    """What the pipeline needs of a detector (see the module docstring)."""

    uses_priors: bool

    def detect(self, image: np.ndarray, priors: Any = None) -> tuple[np.ndarray, np.ndarray]: ...


DETECTORS: Registry = Registry("detector")


def _arrays(boxes: Any, scores: Any) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(boxes, np.float64).reshape(-1, 4), np.asarray(scores, np.float64).reshape(-1)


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
    """A Python function as a detector: ``fn(image) -> (boxes (N, 4), scores (N,))`` or ``-> (N, 5)``."""

    uses_priors = False

    def __init__(self, fn: Callable[[np.ndarray], Any]) -> None:
        self.fn = fn

    def detect(self, image: np.ndarray, priors: Any = None) -> tuple[np.ndarray, np.ndarray]:
        out = self.fn(image)
        if isinstance(out, tuple) and len(out) == 2:
            return _arrays(*out)
        arr = np.asarray(out, np.float64)
        if arr.size == 0:
            return np.zeros((0, 4)), np.zeros(0)
        if arr.ndim != 2 or arr.shape[1] < 5:
            raise SctmotError(f"a detector function must return (boxes, scores) or (N, 5) rows, got {arr.shape}")
        return _arrays(arr[:, :4], arr[:, 4])


@DETECTORS.register("onnx")
class OnnxDetector:
    """A YOLO-style ONNX detector run by onnxruntime (CPU), with letterbox pre- and NMS post-processing.

    Files written by :func:`sctmot.export.onnx.export_detector` carry their settings in the metadata; for other
    files the arguments apply (YOLO defaults: RGB input scaled to ``[0, 1]``).

    Args:
        path: the ``.onnx`` file.
        conf_thresh: candidates scored below are dropped before NMS.
        nms_iou: class-agnostic NMS IoU.
        threads: onnxruntime intra-op threads (0: its default).
    """

    uses_priors = False

    def __init__(self, path: str | Path, conf_thresh: float = 0.01, nms_iou: float = 0.45, threads: int = 0) -> None:
        try:
            import onnxruntime as ort
        except ImportError:
            raise SctmotError("ONNX detectors need onnxruntime: pip install 'sctmot[export]'") from None
        self.path = Path(path)
        if not self.path.is_file():
            raise SctmotError(f"{self.path}: no such ONNX file")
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
        meta = json.loads(self.session.get_modelmeta().custom_metadata_map.get("sctmot", "{}"))
        if "input_size" in meta:
            size = tuple(meta["input_size"])
        elif isinstance(shape[2], int) and isinstance(shape[3], int):
            size = (shape[3], shape[2])
        else:
            raise SctmotError(f"{self.path}: the model's input size is not fixed; export it with a static shape")
        self.input_name, self.input_size = inp.name, (int(size[0]), int(size[1]))
        self.rgb, self.scale = bool(meta.get("rgb", True)), float(meta.get("scale", 1 / 255))
        self.pad_value = int(meta.get("pad_value", 114))
        self.conf_thresh = float(meta.get("conf_thresh", conf_thresh))
        self.nms_iou = float(meta.get("nms_iou", nms_iou))
        self.pre_nms, self.max_det = int(meta.get("pre_nms", 1000)), int(meta.get("max_det", 300))
        self.detect(np.full((self.input_size[1], self.input_size[0], 3), self.pad_value, np.uint8))  # checks the output

    def detect(self, image: np.ndarray, priors: Any = None) -> tuple[np.ndarray, np.ndarray]:
        import torch

        from sctmot.models.detector.boxes import cxcywh_to_xyxy
        from sctmot.models.detector.postprocess import Letterbox, select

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
            out = out.transpose(0, 2, 1)
            scores = out[..., 4:].max(-1)
        else:
            scores = out[..., 4] * (out[..., 5:].max(-1) if out.shape[-1] > 5 else 1.0)
        t = torch.from_numpy(out)
        det = select(cxcywh_to_xyxy(t[..., :4]), torch.from_numpy(np.ascontiguousarray(scores)),
                     torch.zeros(scores.shape, dtype=torch.long), self.conf_thresh, self.nms_iou, self.max_det,
                     self.pre_nms)[0]  # fmt: skip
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


def detector_kind(spec: str | Path) -> str:
    """The registry name a ``--detector`` spec means: ``.onnx`` files are ``onnx``, ``.pt`` files ``ultralytics``,
    anything else (a weights file or a bundled name) ``sctmot``."""
    suffix = Path(spec).suffix.lower()
    return {".onnx": "onnx", ".pt": "ultralytics"}.get(suffix, "sctmot")


def build_detector(
    spec: str | Path | Callable | Any, input_size: tuple[int, int] | None = None, fusion: str | None = None
) -> FrameDetector:
    """A frame detector from a ``--detector`` spec (:func:`detector_kind`), a built detector or a callable.

    ``input_size`` and ``fusion`` (the fusion hook of our weights, :class:`SctmotDetector`) apply to our detector
    loaded from weights only (an ONNX graph has its own size and no hook).
    """
    from sctmot.models.detector import Detector

    if fusion not in (None, "none") and (not isinstance(spec, (str, Path)) or detector_kind(spec) != "sctmot"):
        raise SctmotError(f"--fusion {fusion}: only our detector's weights have a fusion hook (got {spec!r})")
    if isinstance(spec, Detector):
        return SctmotDetector(model=spec)
    if isinstance(spec, FrameDetector):
        return spec
    if callable(spec):
        return CallableDetector(spec)
    kind = detector_kind(spec)
    if kind == "sctmot":
        return DETECTORS.build(kind, weights=spec, input_size=input_size, fusion=fusion)
    if input_size is not None:
        raise SctmotError(
            f"--input {input_size[0]}x{input_size[1]}: only our detector's weights take another input size; "
            f"{spec} ({kind}) runs at its own"
        )
    return DETECTORS.build(kind, path=spec)
