"""Learned predictors (SMTP, EqMotion) behind :class:`~sctmot.motion.base.MotionPredictor`.

A learned model is an ``nn.Module`` ``forward(positions, mask, embeddings=None)`` on centres normalised by
image width/height (DESIGN §2), built from a dataclass config. Each kind registers in
:data:`~sctmot.motion.base.PREDICTORS` as a :class:`LearnedModel`, like the analytic predictors:
``build_predictor("smtp")`` loads the bundled ``sctmot/weights/smtp.safetensors``,
``build_predictor("smtp", weights=path)`` another file of that kind. Weights are safetensors with the model
kind and its config in the file's metadata (:mod:`sctmot.io.weights`).

Example:
    >>> import numpy as np
    >>> from sctmot.models.smtp import SMTPConfig
    >>> p = LearnedPredictor.from_config("smtp", SMTPConfig(history=3, horizon=2, f=16, heads=2, embed_dim=4,
    ...                                                     d_out=16, decoder_hidden=16))
    >>> p.predict(np.zeros((1, 2, 3, 2)) + 50, np.ones((1, 2), bool), (100, 100)).shape
    (1, 2, 2, 2)
    >>> is_learned("smtp"), is_learned("kalman")
    (True, False)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from sctmot.config import from_dict, to_dict
from sctmot.errors import SctmotError
from sctmot.io.weights import bundled_weights, load_weights, resolve_weights, save_weights
from sctmot.models.eqmotion import EqMotion, EqMotionConfig
from sctmot.models.smtp import SMTP, SMTPConfig
from sctmot.models.threads import intra_op_threads
from sctmot.motion.base import PREDICTORS, MotionPredictor

__all__ = [
    "LearnedModel",
    "LearnedPredictor",
    "build_model",
    "is_learned",
    "load_model",
    "model_inputs",
    "pixel_forecast",
    "save_model",
]


class LearnedModel:
    """One kind of learned motion model, as registered in :data:`PREDICTORS`.

    Calling it loads weights into a :class:`LearnedPredictor` (the registry's factory); :meth:`build` makes a
    freshly initialised model for training.

    Args:
        kind: registry name, also stored as the weights files' ``kind``.
        model: the ``nn.Module`` class, built as ``model(config)``.
        config: its config dataclass.
        legacy: config values for weights files written before a field existed (the field's value then, its old
            default), applied under the file's own config, so a later default change does not alter what an old
            file loads as.
    """

    def __init__(self, kind: str, model: type[nn.Module], config: type, legacy: dict[str, Any] | None = None) -> None:
        self.kind, self.model, self.config, self.legacy = kind, model, config, dict(legacy or {})

    def build(self, config: Any | None = None) -> nn.Module:
        """A freshly initialised model (``config`` defaults to the config class's defaults)."""
        return self.model(config or self.config())

    def __call__(
        self, weights: str | Path | None = None, history: int | None = None, horizon: int | None = None
    ) -> LearnedPredictor:
        """Load ``weights`` (default: the bundled ``weights/<kind>.safetensors``), checking T and P when given."""
        pred = LearnedPredictor.from_weights(weights or bundled_weights(self.kind), self.kind)
        for name, want in (("history", history), ("horizon", horizon)):
            have = getattr(pred, name)
            if want is not None and want != have:
                raise SctmotError(f"{pred.path}: {self.kind} weights have {name}={have}, asked for {want}")
        return pred


def is_learned(name: str) -> bool:
    """True when predictor ``name`` is a learned model (fixed T, weights) rather than an analytic one."""
    return name in PREDICTORS and isinstance(PREDICTORS.get(name), LearnedModel)


def _learned(kind: str) -> LearnedModel:
    entry = PREDICTORS.get(kind)
    if not isinstance(entry, LearnedModel):
        raise SctmotError(f"{kind!r} is not a learned motion model")
    return entry


def build_model(kind: str, config: Any | None = None) -> nn.Module:
    """A freshly initialised model of ``kind`` (``smtp`` | ``eqmotion``)."""
    return _learned(kind).build(config)


def save_model(model: nn.Module, kind: str, path: str | Path, info: dict[str, Any] | None = None) -> None:
    """Write ``model`` (kind ``kind``) with its config and ``info`` (:func:`sctmot.io.weights.save_weights`)."""
    save_weights(path, model.state_dict(), kind, to_dict(model.config), info)


def load_model(path: str | Path, kind: str | None = None) -> tuple[nn.Module, str, dict[str, Any]]:
    """Rebuild a model written by :func:`save_model` (a path or a bundled name).

    Returns:
        ``(model, kind, info)``; with ``kind`` given, a file of another kind is an error.
    """
    learned = [n for n in PREDICTORS.names() if is_learned(n)]
    w = load_weights(path, kinds=[kind] if kind else learned)
    spec = _learned(w.kind)
    model = spec.model(from_dict(spec.config, {**spec.legacy, **w.config}, str(w.path)))
    try:
        model.load_state_dict(w.tensors)
    except RuntimeError as exc:
        raise SctmotError(f"{w.path}: weights do not match the {w.kind} model ({str(exc).splitlines()[0]})") from None
    return model.eval(), w.kind, w.info


class LearnedPredictor(MotionPredictor):
    """Wraps a normalised-coordinate motion model as a pixel-space :class:`MotionPredictor`.

    ``predict`` runs under ``torch.inference_mode`` on the whole batch at once, with ``threads`` torch intra-op
    threads (default 1; the process's setting is restored after): a swarm is a small batch, and with torch's
    default pool the tracker's SMTP slows several-fold as soon as anything else runs on the machine. ``threads=0``
    keeps the process's setting.
    """

    threads: int = 1

    fixed_history = True

    def __init__(
        self, model: nn.Module, kind: str, info: dict[str, Any] | None = None, path: Path | None = None
    ) -> None:
        self.model = model.eval()
        self.kind = kind
        self.info = info or {}
        self.path = path
        self.history = model.config.history
        self.horizon = model.config.horizon
        #: Trained with appearance queries E (stage 2): the tracker then feeds it its tracklets' embeddings.
        self.uses_embeddings = bool(self.info.get("embeddings"))

    @classmethod
    def from_config(cls, kind: str, config: Any | None = None) -> LearnedPredictor:
        return cls(build_model(kind, config), kind)

    @classmethod
    def from_weights(cls, path: str | Path, kind: str | None = None) -> LearnedPredictor:
        model, found, info = load_model(path, kind)
        return cls(model, found, info, resolve_weights(path))

    def predict(self, positions, mask, image_size, embeddings=None, sizes=None) -> np.ndarray:
        if np.shape(positions)[-2] != self.history:
            raise SctmotError(f"{self.kind} expects T={self.history} history frames, got {np.shape(positions)[-2]}")
        x, m = model_inputs(positions, mask, image_size, self.model.translation_equivariant)
        with intra_op_threads(self.threads), torch.inference_mode():
            e = None if embeddings is None else torch.as_tensor(np.asarray(embeddings, np.float32))
            d = self.model.displacement(torch.from_numpy(x), torch.from_numpy(m), e).numpy()  # (B, N, P, 2)
        return pixel_forecast(d, positions, m, image_size)


def model_inputs(positions, mask, image_size, relative: bool) -> tuple[np.ndarray, np.ndarray]:
    """A learned model's float32 inputs: centres ``(B, N, T, 2)`` px normalised by ``image_size`` and the mask.

    With ``relative`` (a translation-equivariant model) the centres are first taken relative to the mean last
    position of each swarm's real agents, in float64: float32 then rounds to the swarm's extent, not the image's.
    Padded agents (``mask`` false) are zeros, whatever ``positions`` holds there.
    """
    m = np.asarray(mask, bool)
    pos = np.where(m[:, :, None, None], np.asarray(positions, np.float64), 0.0)  # a padded agent's NaN never enters
    if relative:
        origin = pos[:, :, -1].sum(1, keepdims=True) / np.maximum(m.sum(1)[:, None, None], 1)  # (B, 1, 2)
        pos = np.where(m[:, :, None, None], pos - origin[:, :, None], 0.0)
    return (pos / np.asarray(image_size, np.float64)).astype(np.float32), m


def pixel_forecast(displacement: np.ndarray, positions, mask: np.ndarray, image_size) -> np.ndarray:
    """Forecasts in px, float64: each agent's last observed centre plus the model's normalised
    :meth:`~sctmot.motion.geometry.Forecaster.displacement` ``(B, N, P, 2)``; zeros for masked agents."""
    last = np.asarray(positions, np.float64)[:, :, -1:]  # (B, N, 1, 2)
    out = last + displacement.astype(np.float64) * np.asarray(image_size, np.float64)
    return np.where(mask[..., None, None], out, 0.0)


PREDICTORS.register("smtp")(LearnedModel("smtp", SMTP, SMTPConfig, legacy={"decode": "last"}))
PREDICTORS.register("eqmotion")(LearnedModel("eqmotion", EqMotion, EqMotionConfig))
