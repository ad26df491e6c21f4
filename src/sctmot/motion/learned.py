"""Learned predictors (SMTP, EqMotion) behind :class:`~sctmot.motion.base.MotionPredictor`.

A learned model is an ``nn.Module`` ``forward(positions, mask, embeddings=None)`` on centres
normalised by image width/height (DESIGN §2), built from a dataclass config. Weights are stored as
safetensors with the model kind and its config as JSON in the file's metadata (no pickles).
``build_predictor("smtp")`` without ``weights`` loads the bundled ``sctmot/weights/smtp.safetensors``.

Example:
    >>> import numpy as np
    >>> from sctmot.models.smtp import SMTPConfig
    >>> p = LearnedPredictor.from_config("smtp", SMTPConfig(history=3, horizon=2, f=16, heads=2, embed_dim=4,
    ...                                                     d_out=16, decoder_hidden=16))
    >>> p.predict(np.zeros((1, 2, 3, 2)) + 50, np.ones((1, 2), bool), (100, 100)).shape
    (1, 2, 2, 2)
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from sctmot.config import from_dict, to_dict
from sctmot.errors import SctmotError
from sctmot.io.weights import bundled_weights, resolve_weights
from sctmot.motion.base import PREDICTORS, MotionPredictor
from sctmot.registry import Registry


@dataclass
class ModelSpec:
    """How to build one kind of learned motion model.

    ``legacy`` holds config values for weights files written before a field existed: the field's
    value then (its old default), applied under the file's own config, so a later default change
    does not alter what an old file loads as.
    """

    model: type[nn.Module]
    config: type
    legacy: dict[str, Any] = field(default_factory=dict)


MOTION_MODELS: Registry[ModelSpec] = Registry("learned motion model")


def _register_models() -> None:
    from sctmot.models.eqmotion import EqMotion, EqMotionConfig
    from sctmot.models.smtp import SMTP, SMTPConfig

    MOTION_MODELS.register("smtp")(ModelSpec(SMTP, SMTPConfig, legacy={"decode": "last"}))
    MOTION_MODELS.register("eqmotion")(ModelSpec(EqMotion, EqMotionConfig))


_register_models()


def build_model(kind: str, config: Any | None = None) -> nn.Module:
    """A freshly initialised model of ``kind`` (``smtp`` | ``eqmotion``)."""
    spec = MOTION_MODELS.get(kind)
    return spec.model(config or spec.config())


def save_weights(model: nn.Module, kind: str, path: str | Path, extra: dict[str, Any] | None = None) -> None:
    """Write ``model`` as safetensors with ``{"kind", "config", "extra"}`` JSON metadata."""
    from safetensors.torch import save_file

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = {"kind": kind, "config": json.dumps(to_dict(model.config)), "extra": json.dumps(extra or {})}
    state = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    save_file(state, str(path), metadata=meta)


def load_weights(path: str | Path) -> tuple[nn.Module, str, dict[str, Any]]:
    """Read a model written by :func:`save_weights` (a path or a bundled name); returns ``(model, kind, extra)``."""
    from safetensors import safe_open
    from safetensors.torch import load_file

    path = resolve_weights(path)
    try:
        with safe_open(str(path), framework="pt") as fh:
            meta = fh.metadata() or {}
        state = load_file(str(path))
    except Exception as exc:  # safetensors raises several types for a corrupt file
        raise SctmotError(f"{path}: not a readable safetensors file ({exc})") from None
    if "kind" not in meta or "config" not in meta:
        raise SctmotError(f"{path}: no sctmot motion-model metadata (kind/config)")
    kind = meta["kind"]
    spec = MOTION_MODELS.get(kind)
    config = {**spec.legacy, **json.loads(meta["config"])}
    model = spec.model(from_dict(spec.config, config, str(path)))
    try:
        model.load_state_dict(state)
    except RuntimeError as exc:
        raise SctmotError(f"{path}: weights do not match the {kind} model ({str(exc).splitlines()[0]})") from None
    return model.eval(), kind, json.loads(meta.get("extra", "{}"))


class LearnedPredictor(MotionPredictor):
    """Wraps a normalised-coordinate motion model as a pixel-space :class:`MotionPredictor`.

    ``predict`` runs under ``torch.inference_mode`` on the whole batch at once.
    """

    fixed_history = True

    def __init__(self, model: nn.Module, kind: str, info: dict[str, Any] | None = None) -> None:
        self.model = model.eval()
        self.kind = kind
        self.info = info or {}
        self.history = model.config.history
        self.horizon = model.config.horizon

    @classmethod
    def from_config(cls, kind: str, config: Any | None = None) -> LearnedPredictor:
        return cls(build_model(kind, config), kind)

    @classmethod
    def from_weights(cls, path: str | Path, kind: str | None = None) -> LearnedPredictor:
        model, found, extra = load_weights(path)
        if kind is not None and found != kind:
            raise SctmotError(f"{path}: holds {found!r} weights, not {kind!r}")
        return cls(model, found, extra)

    def predict(self, positions, mask, image_size, embeddings=None, sizes=None) -> np.ndarray:
        pos = np.asarray(positions, dtype=np.float32)
        if pos.shape[-2] != self.history:
            raise SctmotError(f"{self.kind} expects T={self.history} history frames, got {pos.shape[-2]}")
        scale = np.asarray(image_size, dtype=np.float32)
        with torch.inference_mode():
            x = torch.from_numpy(pos / scale)
            m = torch.from_numpy(np.asarray(mask, bool))
            e = None if embeddings is None else torch.as_tensor(np.asarray(embeddings, np.float32))
            out = self.model(x, m, e).numpy() * scale  # (B, N, P, 2) px
        return np.where(np.asarray(mask, bool)[..., None, None], out, 0.0).astype(np.float64)


def tracking_weights(kind: str) -> Path | None:
    """The bundled weights the tracker uses for learned predictor ``kind``, or ``None`` for its default file.

    The tracker feeds its predictor detector-noisy tracklets, so a ``weights/{kind}-tracker.safetensors`` trained for
    that (e.g. with history jitter), where shipped, is the tracker's default; ``forecast`` and ``build_predictor``
    keep ``weights/{kind}.safetensors``. None is shipped at present: on the stage-7 detector's output the bundled
    ``smtp.safetensors`` tracks better than the jitter-trained file that was (BENCHMARKS.md).
    """
    path = bundled_weights(f"{kind}-tracker")
    return path if kind in MOTION_MODELS and path.is_file() else None


def _factory(kind: str):
    def build(weights: str | Path | None = None, history: int | None = None, horizon: int | None = None, **_: Any):
        path = resolve_weights(weights) if weights else bundled_weights(kind)
        pred = LearnedPredictor.from_weights(path, kind)
        for name, want in (("history", history), ("horizon", horizon)):
            have = getattr(pred, name)
            if want is not None and want != have:
                raise SctmotError(f"{path}: {kind} weights have {name}={have}, asked for {want}")
        return pred

    build.__doc__ = f"Load ``{kind}`` weights (default: the bundled ``weights/{kind}.safetensors``)."
    return build


for _kind in ("smtp", "eqmotion"):
    PREDICTORS.register(_kind)(_factory(_kind))
