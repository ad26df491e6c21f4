"""sctmot's models as ONNX graphs for onnxruntime, TensorRT and other runtimes.

One entry point, :func:`export_onnx`, writes whichever model a weights file holds (its ``kind``):

``detector``
    ``images`` ``(1, 3, H, W)`` float32 RGB in ``[0, 255]`` (letterboxed to the input size, pad 114) ->
    ``output`` ``(1, A, 5 + C)``: per anchor ``cx, cy, w, h`` in input pixels, the objectness probability and the
    class probabilities — the layout YOLOX and YOLOv5 exports share, so :class:`~sctmot.detectors.OnnxDetector`
    reads it like any YOLO-style model. A detector with a fusion module other than ``identity`` is refused: it
    needs the tracker's priors each frame and runs in PyTorch.
``smtp`` / ``eqmotion``
    ``positions`` ``(B, N, T, 2)`` float32 box centres divided by the image size, ``mask`` ``(B, N)`` bool ->
    ``forecast`` ``(B, N, P, 2)`` in the same units, each agent's forecast minus its last position (the model's
    :meth:`~sctmot.motion.geometry.Forecaster.displacement`; metadata ``output: displacement``). A
    translation-equivariant model (metadata ``relative: true``) is fed centres relative to the swarm's mean last
    position; :func:`~sctmot.motion.learned.model_inputs` and :func:`~sctmot.motion.learned.pixel_forecast` are
    the pre- and post-processing. ``B`` and the swarm size ``N`` are dynamic. An SMTP trained
    with appearance queries (stage 2) takes ``embeddings`` ``(B, N, T, d)`` (its E) as a third input.
``appearance``
    ``crops`` ``(N, 3, S, S)`` float32 BGR in ``[0, 1]`` (:func:`~sctmot.models.appearance.crop_boxes`) ->
    ``parts`` ``(N, n, d)`` unit part vectors; ``N`` dynamic.

Every file carries ``sctmot`` JSON metadata (the kind, the model's config, and for the detector the pre- and
post-processing settings), so a runtime reproduces the PyTorch outputs. ``fp16=True`` stores weights and
activations in float16 with float32 inputs and outputs (the same signature; for GPU runtimes — onnxruntime's CPU
provider runs it, no faster than float32).

Example (needs the ``export`` extra)::

    export_onnx("detector-nano-synthswarm", "runs/export/detector.onnx")
    export_onnx("smtp", "runs/export/smtp.onnx")
"""

from __future__ import annotations

import contextlib
import io
import json
import logging
import warnings
from dataclasses import asdict
from pathlib import Path
from typing import Any

import torch
from torch import nn

from sctmot.errors import SctmotError

__all__ = ["export_detector", "export_motion", "export_appearance", "export_onnx"]

#: Version of the graphs, part of the export cache's key (2: motion models' displacement output; 3: EqMotion written
#: without the exporter's optimiser, which drops small additive constants).
EXPORT_FORMAT = 3

#: Largest batch / swarm / crop count the dynamic axes admit (torch.export needs a bound; far above any swarm).
MAX_DYNAMIC = 1 << 16


class _Export(nn.Module):
    """Wraps a model for export: floating inputs cast to ``dtype`` (the model's), outputs back to float32."""

    def __init__(self, model: nn.Module, dtype: torch.dtype = torch.float32) -> None:
        super().__init__()
        self.model, self.dtype = model.to(dtype), dtype

    def cast(self, x: torch.Tensor) -> torch.Tensor:
        return x.to(self.dtype)


class _YoloxOutput(_Export):
    """The detector's head output as one ``(B, A, 5 + C)`` tensor of boxes and probabilities."""

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        out = self.model(self.cast(images))
        return torch.cat([out.boxes, out.obj_logits.sigmoid()[..., None], out.cls_logits.sigmoid()], -1).float()


class _Forecast(_Export):
    """A motion model's ``displacement(positions, mask)`` (E = 0): the forecast minus the last position."""

    def forward(self, positions: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        return self.model.displacement(self.cast(positions), mask).float()


class _ForecastE(_Export):
    """A motion model trained with appearance queries: ``displacement(positions, mask, embeddings)``."""

    def forward(self, positions: torch.Tensor, mask: torch.Tensor, embeddings: torch.Tensor) -> torch.Tensor:
        return self.model.displacement(self.cast(positions), mask, self.cast(embeddings)).float()


class _Parts(_Export):
    """The appearance branch: crops to part vectors."""

    def forward(self, crops: torch.Tensor) -> torch.Tensor:
        return self.model(self.cast(crops)).float()


def _write(
    wrapper: type[_Export],
    model: nn.Module,
    inputs: dict[str, torch.Tensor],
    dynamic: dict[str, dict[int, str]],
    output: str,
    path: str | Path,
    meta: dict[str, Any],
    fp16: bool,
    optimize: bool = True,
) -> Path:
    """Export ``wrapper(model)`` called on ``inputs`` (in order) to ``path`` with ``meta`` under ``sctmot``;
    ``optimize``: run the exporter's graph optimiser (onnxruntime optimises the graph again when it loads it)."""
    try:
        import onnx
    except ImportError:
        raise SctmotError("ONNX export needs the export extra: pip install 'sctmot[export]'") from None
    from torch.export import Dim

    module = wrapper(model, torch.float16 if fp16 else torch.float32)
    dims: dict[str, Any] = {}
    shapes = {name: {axis: dims.setdefault(d, Dim(d, min=1, max=MAX_DYNAMIC)) for axis, d in axes.items()}
              for name, axes in dynamic.items()}  # fmt: skip
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # the exporter's notes on shapes and constant folding (warnings, and prints on stdout) are not the user's
    quiet = logging.getLogger("onnxscript")
    level = quiet.level
    quiet.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings(), torch.no_grad(), contextlib.redirect_stdout(io.StringIO()):
            warnings.simplefilter("ignore")
            torch.onnx.export(
                module.eval(), tuple(inputs.values()), str(path), input_names=list(inputs), output_names=[output],
                dynamic_shapes=tuple(shapes.get(n) for n in inputs) if shapes else None, dynamo=True, verbose=False,
                optimize=optimize,
            )  # fmt: skip
    finally:
        quiet.setLevel(level)
    graph = onnx.load(str(path))
    graph.metadata_props.add(key="sctmot", value=json.dumps({**meta, "fp16": fp16}))
    onnx.save(graph, str(path))
    for extra in path.parent.glob(path.name + ".data"):  # the exporter may write weights beside the graph
        extra.unlink()
    return path


def export_detector(
    weights: Any, path: str | Path, input_size: tuple[int, int] | None = None, fp16: bool = False
) -> Path:
    """Write a detector (a weights file, bundled name or a :class:`~sctmot.models.detector.Detector`) to ``path``.

    Args:
        weights: the detector.
        path: the output ``.onnx`` file.
        input_size: the graph's fixed input ``(W, H)`` (default: the detector's own).
        fp16: float16 weights and activations.
    """
    from sctmot.models.detector import Detector, load_detector

    model = weights if isinstance(weights, Detector) else load_detector(weights, input_size=input_size)
    if model.cfg.fusion != "identity":
        raise SctmotError(f"a detector with the {model.cfg.fusion!r} fusion needs track priors; export needs none")
    model = model.eval().fuse_for_inference().to(memory_format=torch.contiguous_format)
    w, h = input_size or tuple(model.cfg.input_size)
    c = model.cfg
    meta = {"kind": "detector", "layout": "yolox", "input_size": [w, h], "rgb": True, "scale": 1.0,
            "pad_value": 114, "conf_thresh": c.conf_thresh, "nms_iou": c.nms_iou, "pre_nms": c.pre_nms,
            "max_det": c.max_det}  # fmt: skip
    return _write(_YoloxOutput, model, {"images": torch.zeros(1, 3, h, w)}, {}, "output", path, meta, fp16)


def export_motion(weights: str | Path, path: str | Path, fp16: bool = False) -> Path:
    """Write a learned motion model (SMTP or EqMotion weights) to ``path``; batch and swarm size dynamic.

    The example swarm for tracing has more agents than the model's neighbour count, so the graph's top-k keeps
    its constant ``k``; :class:`~sctmot.motion.onnx.OnnxPredictor` pads smaller swarms with masked agents, which
    change no real agent's forecast.

    A model whose :attr:`~sctmot.motion.geometry.Forecaster.export_optimised` is False (EqMotion) is written
    without the exporter's optimiser, which rewrites ``x + 1e-12`` as ``x``: EqMotion's norms
    ``sqrt(|v|^2 + 1e-12)`` of a hovering UAV's velocities then differ from PyTorch's. onnxruntime still optimises
    the graph when it loads it.
    """
    from sctmot.motion.learned import LearnedPredictor

    pred = LearnedPredictor.from_weights(weights)
    model = pred.model
    if hasattr(model, "_build_folds"):  # SMTP: trace the folded weights, not a cache filled with traced tensors
        model._folds = model._build_folds
    n = min_agents(model) + 2
    inputs = {"positions": torch.rand(2, n, pred.history, 2), "mask": torch.ones(2, n, dtype=torch.bool)}
    dynamic = {"positions": {0: "batch", 1: "agents"}, "mask": {0: "batch", 1: "agents"}}
    if pred.uses_embeddings:
        e = model.config.embed_dim
        inputs["embeddings"] = torch.zeros(2, n, pred.history, e)
        dynamic["embeddings"] = {0: "batch", 1: "agents"}
    meta = {"kind": pred.kind, "config": asdict(model.config), "history": pred.history, "horizon": pred.horizon,
            "embeddings": pred.uses_embeddings, "min_agents": min_agents(model), "output": "displacement",
            "relative": model.translation_equivariant}  # fmt: skip
    return _write(
        _ForecastE if pred.uses_embeddings else _Forecast,
        model,
        inputs,
        dynamic,
        "forecast",
        path,
        meta,
        fp16,
        optimize=model.export_optimised,
    )


def min_agents(model: nn.Module) -> int:
    """The swarm size from which a motion model's graph has no size-dependent branch (SMTP: neighbours + 1)."""
    return int(getattr(model.config, "neighbours", 0)) + 1


def export_appearance(weights: str | Path, path: str | Path, fp16: bool = False) -> Path:
    """Write the appearance branch to ``path``: crops in, unit part vectors out; the crop count dynamic."""
    from sctmot.models.appearance import load_appearance

    model = load_appearance(weights, fuse=True)
    model.trunk = model.trunk.to(memory_format=torch.contiguous_format)
    model._channels_last = False
    c = model.config
    meta = {"kind": "appearance", "config": asdict(c)}
    crops = torch.rand(2, 3, c.crop, c.crop)
    return _write(_Parts, model, {"crops": crops}, {"crops": {0: "crops"}}, "parts", path, meta, fp16)


def export_onnx(
    weights: str | Path, path: str | Path, input_size: tuple[int, int] | None = None, fp16: bool = False
) -> Path:
    """Write the model a weights file holds (detector, SMTP/EqMotion or appearance branch) as ONNX to ``path``.

    Args:
        weights: a ``.safetensors`` file or a bundled name.
        path: the output ``.onnx`` file.
        input_size: the detector's fixed input ``(W, H)`` (detectors only).
        fp16: float16 weights and activations, float32 inputs and outputs.
    """
    from sctmot.io.weights import load_weights

    kind = load_weights(weights).kind
    if input_size is not None and kind != "detector":
        raise SctmotError(f"--input applies to detectors; {weights} holds {kind!r} weights")
    if kind == "detector":
        return export_detector(weights, path, input_size, fp16)
    if kind == "appearance":
        return export_appearance(weights, path, fp16)
    from sctmot.motion.learned import is_learned

    if is_learned(kind):
        return export_motion(weights, path, fp16)
    raise SctmotError(f"{weights}: no ONNX export for {kind!r} weights")
