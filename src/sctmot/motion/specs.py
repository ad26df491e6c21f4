"""The predictor-spec grammar of the command line: ``NAME``, ``NAME@T`` and ``NAME=PATH``.

- ``NAME``: a registered predictor (:data:`~sctmot.motion.base.PREDICTORS`); learned ones load their bundled
  weights and keep their own T;
- ``NAME@T``: an analytic predictor fed only the last T frames of each window (``cv@8`` on 16-frame windows);
- ``NAME=PATH`` (weights specs): the learned model in PATH (a file or a bundled name) under the label NAME. A
  registered learned NAME must hold weights of that kind; a new label (``smtp-T4``) takes any learned kind; a
  bare PATH is labelled with the kind stored in the file.

Example:
    >>> preds = build_predictors(["cv", "cv@4"], {}, history=8, horizon=12)
    >>> preds["cv"].history, preds["cv@4"].history, preds["cv@4"].fixed_history
    (8, 4, True)
    >>> parse_weight_specs(["t12=smtp-T12"])
    {'t12': PosixPath('smtp-T12')}
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from sctmot.errors import SctmotError
from sctmot.io.weights import read_header
from sctmot.motion.base import PREDICTORS, MotionPredictor, build_predictor
from sctmot.motion.learned import LearnedPredictor, is_learned

__all__ = ["build_predictors", "parse_weight_specs"]


def parse_weight_specs(items: Iterable[str], flag: str = "--weights") -> dict[str, Path]:
    """``NAME=PATH`` items as ``{NAME: PATH}``; a bare ``PATH`` is named after the model kind stored in the file."""
    out: dict[str, Path] = {}
    for item in items:
        name, sep, path = item.partition("=")
        if not sep:
            path, name = item, _kind_of(item)
        if not name or not path:
            raise SctmotError(f"{flag} {item!r}: expected NAME=PATH")
        out[name] = Path(path)
    return out


def _kind_of(path: str) -> str:
    return read_header(path)[1]


def load_labelled(name: str, path: str | Path) -> LearnedPredictor:
    """The learned predictor of ``NAME=PATH``: a registered learned NAME must match the file's kind."""
    if name in PREDICTORS and not is_learned(name):
        raise SctmotError(f"predictor {name!r} is analytic and takes no weights (got {path})")
    return LearnedPredictor.from_weights(path, name if is_learned(name) else None)


def build_predictors(
    names: list[str], weights: dict[str, Path], history: int, horizon: int
) -> dict[str, MotionPredictor]:
    """Predictors by spec: every ``NAME`` / ``NAME@T`` of ``names`` and every ``weights`` label, in that order.

    Each must forecast ``horizon`` frames from at most ``history`` frames (a clear error otherwise).
    """
    out: dict[str, MotionPredictor] = {}
    for name in dict.fromkeys(names + list(weights)):
        base, at, own_t = name.partition("@")
        if name in weights:
            out[name] = load_labelled(name, weights[name])
        elif at:
            if base not in PREDICTORS:
                raise SctmotError(f"unknown predictor {base!r} in {name!r}; known: {', '.join(PREDICTORS.names())}")
            if is_learned(base) or not own_t.isdecimal() or int(own_t) < 2:
                raise SctmotError(f"predictor {name!r}: NAME@T needs an analytic predictor and T >= 2")
            out[name] = build_predictor(base, history=int(own_t), horizon=horizon)
            out[name].fixed_history = True
        else:
            if name not in PREDICTORS:
                raise SctmotError(f"unknown predictor {name!r}; known: {', '.join(PREDICTORS.names())}")
            own = {} if is_learned(name) else {"history": history}  # a learned model keeps its T; checked below
            out[name] = build_predictor(name, horizon=horizon, **own)
        if out[name].horizon != horizon:
            raise SctmotError(f"predictor {name!r} forecasts {out[name].horizon} frames, --horizon is {horizon}")
        if out[name].history > history:
            raise SctmotError(f"predictor {name!r} needs T={out[name].history} history frames, --history is {history}")
    return out
