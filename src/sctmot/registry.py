"""A small name -> constructor registry, so ablations are a config switch, not a code fork.

A registry may name the modules that fill it (``plugins``): they are imported on the first lookup, so a
registry low in the import graph (motion predictors, trackers) can hold entries defined in modules above it
(SMTP's adapter imports the model) without an import cycle, and ``import sctmot`` stays light.

:meth:`Registry.build` checks keyword arguments against the constructor's signature before calling it, so a
typo (``build("kalman", horizn=3)``) is an error naming the argument instead of a silently ignored setting.

Example:
    >>> PREDICTORS = Registry("predictor")
    >>> @PREDICTORS.register("cv")
    ... class ConstantVelocity:
    ...     def __init__(self, horizon: int = 12) -> None:
    ...         self.horizon = horizon
    >>> PREDICTORS.build("cv", horizon=3).horizon
    3
    >>> PREDICTORS.build("cv", horizn=3)
    Traceback (most recent call last):
    ...
    sctmot.errors.SctmotError: predictor 'cv': unknown argument(s) ['horizn']; accepts: ['horizon']
"""

from __future__ import annotations

import importlib
import inspect
import numbers
from collections.abc import Callable, Iterator
from typing import Any, Generic, TypeVar

from sctmot.errors import SctmotError

T = TypeVar("T")


class Registry(Generic[T]):
    """Maps names to classes or factories of one kind (predictors, fusions, trackers, ...).

    Args:
        kind: what the entries are, for error messages ("motion predictor").
        plugins: modules that register entries, imported on the first lookup.
    """

    def __init__(self, kind: str, plugins: tuple[str, ...] = ()) -> None:
        self.kind = kind
        self._items: dict[str, T] = {}
        self._plugins = tuple(plugins)
        self._loaded = not plugins

    def register(self, name: str) -> Callable[[T], T]:
        """Decorator that registers ``obj`` under ``name`` (names are unique)."""

        def deco(obj: T) -> T:
            if name in self._items:
                raise ValueError(f"{self.kind} {name!r} is registered twice")
            self._items[name] = obj
            return obj

        return deco

    def _load(self) -> None:
        if not self._loaded:
            self._loaded = True  # before importing: a plugin's own lookups must not re-enter
            for module in self._plugins:
                importlib.import_module(module)

    def get(self, name: str) -> T:
        """Return the object registered as ``name``; a clear error lists the known names."""
        self._load()
        try:
            return self._items[name]
        except KeyError:
            known = ", ".join(self.names()) or "none"
            raise SctmotError(f"unknown {self.kind} {name!r}; known: {known}") from None

    def build(self, name: str, *args: Any, **kwargs: Any) -> Any:
        """Instantiate the object registered as ``name``; unknown keyword arguments are an error naming them."""
        obj = self.get(name)
        check_kwargs(obj, kwargs, f"{self.kind} {name!r}")
        return obj(*args, **kwargs)  # type: ignore[operator]

    def names(self) -> list[str]:
        self._load()
        return sorted(self._items)

    def __contains__(self, name: object) -> bool:
        self._load()
        return name in self._items

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())


def check_kwargs(fn: Callable[..., Any], kwargs: dict[str, Any], what: str) -> None:
    """Raise :class:`SctmotError` when ``fn`` (a function or class) takes none of some keyword ``kwargs``."""
    try:
        params = inspect.signature(fn).parameters
    except (TypeError, ValueError):  # builtins without a signature: let the call decide
        return
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return
    names = [n for n, p in params.items() if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
    unknown = sorted(set(kwargs) - set(names))
    if unknown:
        raise SctmotError(f"{what}: unknown argument(s) {unknown}; accepts: {names}")


def check_settings(
    fn: Callable[..., Any],
    kwargs: dict[str, Any],
    what: str,
    ranges: dict[str, str] | None = None,
    choices: dict[str, tuple[Any, ...]] | None = None,
) -> None:
    """:func:`check_kwargs`, then each value against the type of its parameter's default (an int where the default
    is an int, a number where it is a float, true/false, text), inside ``ranges`` (else: ints >= 0 where the
    default is >= 0, floats finite; :func:`~sctmot.config.check_value`) and one of ``choices``. For settings passed
    as keywords: a fusion module's, a baseline tracker's.

    Example:
        >>> def tracker(track_thresh: float = 0.5, buffer: int = 30): ...
        >>> check_settings(tracker, {"track_thresh": "high"}, "bytetrack")
        Traceback (most recent call last):
        ...
        sctmot.errors.SctmotError: bytetrack: track_thresh = 'high' must be a number
    """
    from sctmot.config import check_value

    check_kwargs(fn, kwargs, what)
    try:
        params = inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return
    kinds = {bool: "true or false", int: "an integer", float: "a number", str: "text"}
    for key, value in kwargs.items():
        default = params[key].default if key in params else None
        kind = next((k for k in kinds if isinstance(default, k)), None)  # bool before int: a bool is an int
        number = isinstance(value, numbers.Real) and not isinstance(value, bool)
        ok = {bool: isinstance(value, bool), int: number and isinstance(value, numbers.Integral), float: number,
              str: isinstance(value, str), None: True}[kind]  # fmt: skip
        if not ok:
            raise SctmotError(f"{what}: {key} = {value!r} must be {kinds[kind]}")  # type: ignore[index]
        spec = (ranges or {}).get(key)
        if spec is None and kind is int and not isinstance(value, bool) and default < 0:
            continue  # a negative default (-1: none) leaves the sign open
        check_value(what, key, value, spec)
        allowed = (choices or {}).get(key)
        if allowed is not None and value not in allowed:
            raise SctmotError(f"{what}: {key} = {value!r} must be one of {list(allowed)}")
