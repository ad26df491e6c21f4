"""The detector as an ONNX graph with YOLOX-style output, for onnxruntime and other runtimes.

The graph takes ``images`` ``(1, 3, H, W)`` float32 RGB in ``[0, 255]`` (letterboxed to the input size, pad 114)
and returns ``output`` ``(1, A, 5 + C)``: per anchor ``cx, cy, w, h`` in input pixels, the objectness probability
and the class probabilities — the layout YOLOX and YOLOv5 exports share, so :class:`~sctmot.detectors.OnnxDetector`
reads it like any YOLO-style model. The preprocessing and post-processing settings are stored in the file's
metadata (``sctmot`` key, JSON), so a runtime reproduces the PyTorch detector's detections. The fusion hook is not
exported (a fused detector needs the tracker's priors and runs in PyTorch).

Example (needs the ``export`` extra)::

    export_detector("detector-nano-synthswarm", "detector.onnx")
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import torch
from torch import nn

from sctmot.errors import SctmotError
from sctmot.models.detector import Detector, load_detector

__all__ = ["export_detector"]


class _YoloxOutput(nn.Module):
    """The detector's head output as one ``(B, A, 5 + C)`` tensor of boxes and probabilities."""

    def __init__(self, model: Detector) -> None:
        super().__init__()
        self.model = model

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        out = self.model(images)
        return torch.cat([out.boxes, out.obj_logits.sigmoid()[..., None], out.cls_logits.sigmoid()], -1)


def export_detector(
    weights: str | Path | Detector, path: str | Path, input_size: tuple[int, int] | None = None
) -> Path:
    """Write ``weights`` (a weights file, bundled name or a :class:`Detector`) as ONNX to ``path``.

    Args:
        weights: the detector.
        path: the output ``.onnx`` file.
        input_size: the graph's fixed input ``(W, H)`` (default: the detector's own).
    """
    try:
        import onnx
    except ImportError:
        raise SctmotError("ONNX export needs the export extra: pip install 'sctmot[export]'") from None
    model = weights if isinstance(weights, Detector) else load_detector(weights, input_size=input_size)
    if model.cfg.fusion != "identity":
        raise SctmotError(f"a detector with the {model.cfg.fusion!r} fusion needs track priors; export needs none")
    model = model.eval().fuse_for_inference().to(memory_format=torch.contiguous_format)
    w, h = input_size or tuple(model.cfg.input_size)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore")  # the exporter's notes on dynamic shapes (the graph is static)
        torch.onnx.export(
            _YoloxOutput(model), (torch.zeros(1, 3, h, w),), str(path),
            input_names=["images"], output_names=["output"], dynamo=True, verbose=False,
        )  # fmt: skip
    graph = onnx.load(str(path))
    c = model.cfg
    meta = {"layout": "yolox", "input_size": [w, h], "rgb": True, "scale": 1.0, "pad_value": 114,
            "conf_thresh": c.conf_thresh, "nms_iou": c.nms_iou, "pre_nms": c.pre_nms, "max_det": c.max_det}  # fmt: skip
    graph.metadata_props.add(key="sctmot", value=json.dumps(meta))
    onnx.save(graph, str(path))
    for extra in path.parent.glob(path.name + ".data"):  # the exporter may write weights beside the graph
        extra.unlink()
    return path
