"""Dataclass configs <-> YAML presets.

Every component keeps its hyperparameters in one dataclass whose defaults are the constructor
defaults; YAML presets under ``sctmot/configs/`` only override fields.

Example:
    >>> from dataclasses import dataclass
    >>> @dataclass
    ... class C:
    ...     a: int = 1
    ...     b: float = 2.0
    >>> from_dict(C, {"b": 3})
    C(a=1, b=3.0)
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
import os
import re
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml

from sctmot.errors import InputFileError, SctmotError

C = TypeVar("C")

CONFIG_DIR = Path(__file__).parent / "configs"


def from_dict(cls: type[C], data: dict[str, Any] | None, source: str = "config", path: str = "") -> C:
    """Build dataclass ``cls`` from ``data``; unknown keys and values unlike the field's default (a string for a
    flag, a float for a count) are errors naming ``source`` and the field's dotted ``path``.

    Nested dataclass fields are built recursively from nested dicts.

    Example:
        >>> @dataclasses.dataclass
        ... class Inner:
        ...     window: int = 16
        >>> @dataclasses.dataclass
        ... class Outer:
        ...     tracker: Inner = dataclasses.field(default_factory=Inner)
        >>> from_dict(Outer, {"tracker": {"window": "x"}}, "--set")
        Traceback (most recent call last):
        ...
        sctmot.errors.SctmotError: --set: tracker.window: expected a value like 16, got 'x'
    """
    data = dict(data or {})
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - set(fields), key=str)
    if unknown:
        where = f" {path.rstrip('.')}:" if path else ""
        raise SctmotError(f"{source}:{where} unknown field(s) {unknown} for {cls.__name__}; known: {sorted(fields)}")
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        ftype = fields[name].type
        default = _default_of(fields[name])
        if dataclasses.is_dataclass(default) and isinstance(value, dict):
            kwargs[name] = from_dict(type(default), value, source, f"{path}{name}.")
        elif isinstance(ftype, type) and dataclasses.is_dataclass(ftype) and isinstance(value, dict):
            kwargs[name] = from_dict(ftype, value, source, f"{path}{name}.")
        elif default is None:  # nothing to compare with: the annotation says what the field holds
            kwargs[name] = _like_hint(_hints(cls).get(name), value, f"{source}: {path}{name}")
        elif value is None:  # null only where the field may be None (``appearance: null``: no appearance branch)
            hint = _hints(cls).get(name)
            if hint is not None and type(None) not in typing.get_args(hint) and hint is not Any:
                raise SctmotError(f"{source}: {path}{name}: expected a value like {default!r}, got None")
            kwargs[name] = None
        else:
            hint = _hints(cls).get(name)
            variable = typing.get_origin(hint) is tuple and typing.get_args(hint)[-1:] == (Ellipsis,)
            like = list(default) if variable else default  # tuple[T, ...]: any length
            value = _like(like, value, f"{source}: {path}{name}")
            kwargs[name] = tuple(value) if isinstance(default, tuple) and isinstance(value, list) else value
    return cls(**kwargs)


_INTERVAL = re.compile(r"([\[(])\s*(\S+?)\s*,\s*(\S*?)\s*([\])])")


def check_ranges(cfg: Any, source: str, ranges: typing.Mapping[str, str]) -> None:
    """One error naming the first numeric field of dataclass ``cfg`` out of range: the fields of ``ranges`` in their
    interval (``"(0, inf)"``, ``"[0, 1)"``, ``"[1, )"``: an empty bound is open-ended), every other float finite and
    every other int >= 0; a tuple of numbers field by field. NaN is out of every range.

    Example:
        >>> from dataclasses import dataclass
        >>> @dataclass
        ... class Opt:
        ...     lr: float = 1e-3
        ...     epochs: int = 2
        >>> check_ranges(Opt(lr=-1.0), "train config", {"lr": "(0, inf)"})
        Traceback (most recent call last):
        ...
        sctmot.errors.SctmotError: train config: lr = -1.0 is out of range (0, inf)
    """
    for f in dataclasses.fields(cfg):
        check_value(source, f.name, getattr(cfg, f.name), ranges.get(f.name))


def check_value(source: str, name: str, value: Any, spec: str | None = None) -> None:
    """:func:`check_ranges` for one value (a number or a tuple of numbers; anything else passes): in ``spec``'s
    interval, or without one finite (a float) or >= 0 (an int). For settings passed as keywords (a fusion module's).

    Example:
        >>> check_value("fusion 'tgstff'", "heads", 0, "[1, )")
        Traceback (most recent call last):
        ...
        sctmot.errors.SctmotError: fusion 'tgstff': heads = 0 is out of range [1, )
    """
    values = value if isinstance(value, tuple) else (value,)
    if not values or not all(isinstance(v, numbers.Real) and not isinstance(v, bool) for v in values):
        return
    for v in values:
        whole = isinstance(v, numbers.Integral)
        ok = _in_interval(float(v), spec) if spec else (v >= 0 if whole else math.isfinite(v))
        if not ok:
            shown = f"is out of range {spec}" if spec else ("must be >= 0" if whole else "must be finite")
            raise SctmotError(f"{source}: {name} = {value} {shown}")


def comma_names(text: str, flag: str, example: str, allow_empty: bool = False) -> list[str]:
    """The names of a comma-separated option (blanks dropped); one error when there is none (unless
    ``allow_empty``) or one is named twice (its rows would repeat, or a dict would silently keep one).

    Example:
        >>> comma_names("cv, kalman", "--predictors", "cv,kalman")
        ['cv', 'kalman']
        >>> comma_names("cv,cv", "--predictors", "cv,kalman")
        Traceback (most recent call last):
        ...
        sctmot.errors.SctmotError: --predictors 'cv,cv': 'cv' is named twice
    """
    names = [n.strip() for n in str(text).split(",") if n.strip()]
    if not names and not allow_empty:
        raise SctmotError(f"{flag} {text!r}: name at least one (e.g. {example})")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise SctmotError(f"{flag} {text!r}: {', '.join(map(repr, twice))} is named twice")
    return names


def check_argument(value: Any, kind: type, name: str, what: str | None = None, hint: str = "") -> None:
    """A ``TypeError`` naming argument ``name`` when ``value`` is neither ``None`` nor a ``kind`` (``what``
    describes it, default "a <kind>"): a constructor's mistake reported where it was made, not as an
    AttributeError from inside.

    Example:
        >>> check_argument(5, dict, "config")
        Traceback (most recent call last):
        ...
        TypeError: config must be a dict or None, got int 5
    """
    if value is not None and not isinstance(value, kind):
        what = what or f"a {kind.__name__}"
        raise TypeError(f"{name} must be {what} or None, got {type(value).__name__} {value!r:.60}{hint}")


def check_choices(cfg: Any, source: str, choices: typing.Mapping[str, typing.Iterable[Any]]) -> None:
    """One error for the first field of dataclass ``cfg`` named in ``choices`` whose value is not one of them."""
    for name, allowed in choices.items():
        value, allowed = getattr(cfg, name), list(allowed)
        if value not in allowed:
            raise SctmotError(f"{source}: {name} = {value!r} must be one of {allowed}")


def check_pairs(cfg: Any, source: str, names: typing.Iterable[str]) -> None:
    """One error for the first field of ``names`` (``(low, high)`` ranges of dataclass ``cfg``) whose low end is
    above its high end (or NaN)."""
    for name in names:
        low, high = getattr(cfg, name)
        if not low <= high:
            raise SctmotError(f"{source}: {name} = {[low, high]} must be [low, high] with low <= high")


def _in_interval(v: float, spec: str) -> bool:
    m = _INTERVAL.fullmatch(spec.strip())
    if m is None:
        raise ValueError(f"bad interval {spec!r}")
    left, lo, hi, right = m.groups()
    lo_v, hi_v = float(lo or "-inf"), float(hi or "inf")
    above = v >= lo_v if left == "[" else v > lo_v
    below = v <= hi_v if right == "]" else v < hi_v
    return above and below and not math.isnan(v)


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    """The resolved field annotations of dataclass ``cls`` (empty when they cannot be resolved)."""
    try:
        return typing.get_type_hints(cls)
    except Exception:  # an annotation naming something not importable at run time: no check
        return {}


def _like_hint(hint: Any, value: Any, where: str) -> Any:
    """``value`` checked against a field annotation such as ``str | None`` or ``tuple[int, int] | None`` (plain
    classes and tuples/lists of them; anything else passes unchecked).

    Example:
        >>> _like_hint(tuple[int, int] | None, [640, 384], "input_size")
        (640, 384)
        >>> _like_hint(str | None, 5, "weights")
        Traceback (most recent call last):
        ...
        sctmot.errors.SctmotError: weights: expected str | None, got 5
    """
    if value is None or hint is None:
        return value
    union = typing.get_origin(hint) in (typing.Union, types.UnionType)
    options = [a for a in (typing.get_args(hint) if union else (hint,)) if a is not type(None)]
    for option in options:
        origin, inner = typing.get_origin(option) or option, typing.get_args(option)
        if origin in (tuple, list) and isinstance(value, (list, tuple)):
            types_ = inner[:1] * len(value) if origin is list or (len(inner) == 2 and inner[1] is Ellipsis) else inner
            if len(types_) == len(value) or not inner:
                items = [v if not inner else _simple(t, v) for t, v in zip(types_, value, strict=False)]
                if all(i is not _NO for i in items):
                    return tuple(items) if origin is tuple else items
        elif isinstance(origin, type) and origin not in (tuple, list):
            checked = _simple(origin, value)
            if checked is not _NO:
                return checked
        elif not isinstance(origin, type):
            return value  # a generic the check does not model (Any, Callable, ...): unchecked
    raise SctmotError(f"{where}: expected {_hint_name(hint)}, got {value!r}")


_NO = object()


def _number(value: Any) -> Any:
    """``value`` as a float when it is a number (ints promote, bools are not numbers), else ``_NO``."""
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else _NO


def _simple(kind: Any, value: Any) -> Any:
    """``value`` as ``kind`` when it is one (ints promote to floats, bools are not numbers), else ``_NO``."""
    if not isinstance(kind, type):
        return value
    if kind is float:
        return _number(value)
    if kind is int:
        return value if isinstance(value, int) and not isinstance(value, bool) else _NO
    return value if isinstance(value, kind) else _NO


def _hint_name(hint: Any) -> str:
    return hint.__name__ if isinstance(hint, type) else str(hint).replace("typing.", "")


def _default_of(field: dataclasses.Field) -> Any:
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
        return field.default_factory()  # type: ignore[misc]
    return None


def to_dict(cfg: Any) -> dict[str, Any]:
    """Plain-dict form of a dataclass config (tuples become lists, for YAML/JSON)."""

    def conv(v: Any) -> Any:
        if isinstance(v, tuple):
            return [conv(x) for x in v]
        if isinstance(v, dict):
            return {k: conv(x) for k, x in v.items()}
        return v

    return {k: conv(v) for k, v in dataclasses.asdict(cfg).items()}


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping with a clear one-line error for a missing, non-UTF-8 or malformed file.

    Raises:
        SctmotError: no such file.
        InputFileError: not UTF-8 text, not YAML, or not a mapping with text keys (file and line).
    """
    from sctmot.textfile import read_text_file

    path = Path(path)
    if not path.is_file():
        raise SctmotError(f"{path}: no such config file")
    text = read_text_file(path)
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)
    except RecursionError:
        raise InputFileError(path, None, "invalid YAML: nested too deeply") from None
    except (yaml.YAMLError, ValueError) as exc:  # ValueError: a value YAML cannot build, e.g. the date 2001-13-45
        mark = getattr(exc, "problem_mark", None)
        line = None if mark is None else mark.line + 1
        what = getattr(exc, "problem", None) or str(exc)
        context = getattr(exc, "context", None)
        msg = " ".join((f"invalid YAML: {what}" + (f" ({context})" if context else "")).split())
        raise InputFileError(path, line, msg) from None
    if data is None:
        return {}
    if not isinstance(data, dict) or not all(isinstance(k, str) for k in data):
        raise InputFileError(path, 1, "expected a mapping of config fields (name: value)")
    return data


class _UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's safe loader, but a key given twice in one mapping is an error (PyYAML keeps the last silently: a
    config edited by hand would lose the first value unnoticed)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":  # ``<<: *anchor``: PyYAML flattens it; keys may repeat
                continue
            key = self.construct_object(key_node, deep=deep)
            if not isinstance(key, typing.Hashable):
                continue  # PyYAML's own error follows
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"key {key!r} given twice in one mapping", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node: yaml.ScalarNode) -> int:
        """YAML 1.2's integers: decimal (``010`` is ten, not YAML 1.1's octal eight), ``0x`` hex, ``0o`` octal."""
        text = str(self.construct_scalar(node))
        sign, digits = (-1, text[1:]) if text[:1] == "-" else (1, text.lstrip("+"))
        base = {"0x": 16, "0o": 8}.get(digits[:2].lower(), 10)
        return sign * int(digits[2:] if base != 10 else digits, base)


#: YAML 1.2's number forms, replacing YAML 1.1's (which read ``1:30`` as 90, ``010`` as eight, ``1e-3`` as text and
#: accepted ``0b11`` and ``1_000``): a value that looks like none of them is text, which the field's check refuses.
_INT = re.compile(r"^(?:[-+]?[0-9]+|0x[0-9a-fA-F]+|0o[0-7]+)$")
_FLOAT = re.compile(
    r"^(?:[-+]?(?:\.[0-9]+|[0-9]+\.[0-9]*)(?:[eE][-+]?[0-9]+)?|[-+]?[0-9]+[eE][-+]?[0-9]+"
    r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"
)
_NUMBER_TAGS = ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float")
_UniqueKeyLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag not in _NUMBER_TAGS]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_UniqueKeyLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT, list("-+0123456789."))
_UniqueKeyLoader.add_implicit_resolver("tag:yaml.org,2002:int", _INT, list("-+0123456789"))
_UniqueKeyLoader.add_constructor("tag:yaml.org,2002:int", _UniqueKeyLoader.construct_yaml_int)


def with_overrides(cfg: C, params: dict[str, Any], source: str = "overrides") -> C:
    """``cfg`` with (dotted) field overrides applied; unknown fields are an error naming ``source``.

    Example:
        >>> from sctmot.tracking import TrackerConfig
        >>> with_overrides(TrackerConfig(), {"spatial.sigma": 1.5, "window": 20}).spatial.sigma
        1.5
    """
    data = to_dict(cfg)
    for key, value in params.items():
        node = data
        *parents, leaf = key.split(".")
        for name in parents:
            if not isinstance(node.get(name), dict):
                raise SctmotError(f"{source}: {key!r} names no nested config field of {type(cfg).__name__}")
            node = node[name]
        if leaf in node:
            value = _like(node[leaf], value, f"{source}: {key}")
            if isinstance(node[leaf], dict) and isinstance(value, dict):  # a nested config: merged, at every depth
                value = _merged(node[leaf], value)
        node[leaf] = value
    return from_dict(type(cfg), data, source)


def _merged(old: dict[str, Any], new: dict[str, Any]) -> dict[str, Any]:
    """``new``'s fields over ``old``'s, nested dicts merged the same way."""
    out = dict(old)
    for k, v in new.items():
        out[k] = _merged(out[k], v) if isinstance(out.get(k), dict) and isinstance(v, dict) else v
    return out


def _like(old: Any, new: Any, where: str) -> Any:
    """``new`` checked against the type of the field's current value ``old`` (ints promote to floats)."""
    if old is None or new is None:
        return new
    if isinstance(old, bool) or isinstance(new, bool):
        ok = isinstance(old, bool) and isinstance(new, bool)
    elif isinstance(old, float):
        number = _number(new)
        ok = number is not _NO
        new = number if ok else new
    elif isinstance(old, int):
        ok = isinstance(new, int)
    elif isinstance(old, tuple):  # a fixed-size tuple: as many values, each like the default's
        ok = isinstance(new, (list, tuple)) and len(new) == len(old)
        if ok:
            new = [_like(o, n, f"{where}[{i}]") for i, (o, n) in enumerate(zip(old, new, strict=True))]
        elif isinstance(new, (list, tuple)):
            raise SctmotError(f"{where}: expected {len(old)} values like {list(old)!r}, got {list(new)!r}")
    elif isinstance(old, list):
        ok = isinstance(new, (list, tuple))
    else:
        ok = isinstance(new, type(old))
    if not ok:
        raise SctmotError(f"{where}: expected a value like {old!r}, got {new!r}")
    return new


def parse_overrides(items: tuple[str, ...] | list[str], flag: str) -> dict[str, Any]:
    """``("anchor=kalman", "spatial.sigma=0.8")`` -> ``{"anchor": "kalman", "spatial.sigma": 0.8}``.

    Values are read as YAML scalars; ``flag`` names the option in the error for a malformed item.
    """
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise SctmotError(f"{flag} {item!r}: expected KEY=VALUE")
        out[key.strip()] = yaml.load(value, Loader=_UniqueKeyLoader)
    return out


def config_path(preset_or_path: str | Path) -> Path:
    """A bundled preset's file (``sctmot/configs/<name>.yaml``) for a bare name, else the path itself."""
    if not isinstance(preset_or_path, str | os.PathLike):
        raise TypeError(f"a config is a bundled preset's name or a YAML path, got {type(preset_or_path).__name__}")
    if not str(preset_or_path):  # `--config ''`: pathlib would read it as the current folder
        raise SctmotError("config: an empty name; give a bundled preset's name or a YAML file")
    p = Path(preset_or_path)
    if not p.suffix and (CONFIG_DIR / f"{preset_or_path}.yaml").is_file():
        return CONFIG_DIR / f"{preset_or_path}.yaml"
    return p


def load_config(cls: type[C], preset_or_path: str | Path | None = None) -> C:
    """Load ``cls`` from a bundled preset name (``sctmot/configs/<name>.yaml``) or a YAML path."""
    if preset_or_path is None:
        return cls()
    p = config_path(preset_or_path)
    return from_dict(cls, load_yaml(p), str(p))
