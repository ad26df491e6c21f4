"""Weights files: safetensors with one metadata schema for every model, found by path or bundled name.

A weights file holds tensors only (no pickles) and, in its safetensors header, JSON metadata::

    format  "sctmot"
    kind    the model: "detector", "smtp", "eqmotion", ...
    config  the model's config dataclass as a dict (enough to rebuild the model)
    info    provenance: the training command, data, recipe, validation figures

:func:`load_weights` checks the file and the kind before any model is built: a truncated, foreign or
wrong-kind file, or one holding NaN or inf, is one :class:`~sctmot.errors.SctmotError` line naming the file and
what was wrong. Files written by sctmot 0.1 before this schema (``format: sctmot-detector``, or motion files with
``kind``/``extra``) are read as well.

``--weights`` options take a path or the name of a bundled file (``sctmot/weights``), with or without
``.safetensors``.

Example:
    >>> import tempfile, pathlib, torch
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "m.safetensors"
    >>> _ = save_weights(p, {"w": torch.ones(2)}, "toy", {"size": 2}, {"command": "doc"})
    >>> w = load_weights(p, kinds=("toy",))
    >>> w.kind, w.config, w.info, w.tensors["w"].tolist()
    ('toy', {'size': 2}, {'command': 'doc'}, [1.0, 1.0])
    >>> load_weights(p, kinds=("smtp",))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    sctmot.errors.SctmotError: ...m.safetensors: holds 'toy' weights, expected smtp
    >>> resolve_weights("smtp").name
    'smtp.safetensors'
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sctmot.errors import SctmotError
from sctmot.io.atomic import atomic_path

if TYPE_CHECKING:
    import torch

__all__ = [
    "BUNDLED_DIR",
    "WeightsFile",
    "bundled_weights",
    "load_weights",
    "read_header",
    "resolve_weights",
    "save_weights",
]

BUNDLED_DIR = Path(str(resources.files("sctmot") / "weights"))
FORMAT = "sctmot"


@dataclass
class WeightsFile:
    """A loaded weights file: its tensors and metadata."""

    path: Path
    kind: str
    config: dict[str, Any]
    info: dict[str, Any] = field(default_factory=dict)
    tensors: dict[str, torch.Tensor] = field(default_factory=dict)


def bundled_weights(name: str) -> Path:
    """The path of bundled file ``name`` (``.safetensors`` added when missing); it may not exist."""
    stem = name if name.endswith(".safetensors") else f"{name}.safetensors"
    return BUNDLED_DIR / stem


def resolve_weights(name_or_path: str | Path) -> Path:
    """An existing file, else, for a bare name (no folder), the bundled file of that name; else a clear error.

    A missing path with a folder never falls back to a bundled file of the same name
    (``runs/x/detector-nano-synthswarm.safetensors`` must not silently load the bundled detector).
    """
    if not isinstance(name_or_path, str | os.PathLike):
        raise TypeError(f"weights must be a file path or a bundled name, got {name_or_path!r}")
    if not str(name_or_path):  # `--detector ''` on the command line
        raise SctmotError("weights: an empty name; give a weights file or a bundled name")
    path = Path(name_or_path)
    if path.is_file():
        return path
    if path.is_dir():
        raise SctmotError(f"{name_or_path}: is a folder, not a weights file")
    if path.parent == Path("."):
        bundled = bundled_weights(path.name)
        if bundled.is_file():
            return bundled
        raise SctmotError(f"{name_or_path}: no such weights file (nor a bundled one in sctmot/weights)")
    raise SctmotError(f"{name_or_path}: no such weights file")


def save_weights(
    path: str | Path,
    tensors: Mapping[str, torch.Tensor],
    kind: str,
    config: Mapping[str, Any],
    info: Mapping[str, Any] | None = None,
    base: str | None = None,
) -> Path:
    """Write ``tensors`` (e.g. a ``state_dict``) with the metadata schema of this module; returns the path.

    With ``base`` (a weights file of the same kind: a bundled name, or a file name in ``path``'s folder), the
    tensors equal to the base's are left out and the header records the base and the SHA-256 of its bytes;
    :func:`load_weights` puts them back from the base, and refuses a base that has changed since. A model that
    changes only part of another (a fusion module trained inside a frozen bundled detector) then costs only that
    part on disk.
    """
    from safetensors.torch import save_file

    path = Path(path)
    own = {k: v.detach().cpu().contiguous() for k, v in tensors.items()}
    meta = {"format": FORMAT, "kind": kind, "config": json.dumps(dict(config)), "info": json.dumps(dict(info or {}))}
    if base is not None:
        base_path = _base_path(path, base, f"base {base!r} of {path}")
        shared = load_weights(base_path, kinds=(kind,)).tensors
        own = {k: v for k, v in own.items() if not (k in shared and _same(v, shared[k]))}
        meta |= {"base": base, "base_sha256": _sha256(base_path)}
    with atomic_path(path) as tmp:  # a kill never leaves half a file
        save_file(own, str(tmp), metadata=meta)
    return path


def read_metadata(name_or_path: str | Path) -> tuple[Path, dict[str, str]]:
    """The resolved path and raw header metadata of a weights file (tensors are not read)."""
    from safetensors import safe_open

    path = resolve_weights(name_or_path)
    try:
        with safe_open(str(path), framework="pt") as fh:
            return path, dict(fh.metadata() or {})
    except Exception as exc:  # safetensors raises several types for a truncated or foreign file
        raise _unreadable(path, exc) from None


def read_header(name_or_path: str | Path, kinds: Iterable[str] | None = None) -> tuple[Path, str, dict, dict]:
    """``(path, kind, config, info)`` of a weights file's header (tensors are not read), checking that it holds
    one of ``kinds`` (any when ``None``)."""
    path, meta = read_metadata(name_or_path)
    return (path, *_checked(path, meta, kinds))


def _checked(path: Path, meta: dict[str, str], kinds: Iterable[str] | None) -> tuple[str, dict, dict]:
    """``(kind, config, info)`` of ``path``'s header ``meta``, which must hold one of ``kinds``."""
    kind, config, info = _parse(path, meta)
    if not kind or not isinstance(kind, str):
        raise SctmotError(f"{path}: not an sctmot weights file (no kind/config metadata)")
    if not isinstance(config, dict) or not isinstance(info, dict):
        raise SctmotError(f"{path}: damaged weights metadata (its config and info must be JSON objects)")
    allowed = None if kinds is None else tuple(kinds)
    if allowed is not None and kind not in allowed:
        raise SctmotError(f"{path}: holds {kind!r} weights, expected {' or '.join(allowed)}")
    return kind, config, info


def _unreadable(path: Path, exc: BaseException) -> Exception:
    """The error for a weights file that did not read: a :class:`MemoryError` when memory ran out (safetensors
    reports ENOMEM as its own error; the CLI prints memory errors as such, exit 1), else "not a readable file"."""
    if isinstance(exc, MemoryError) or "os error 12" in str(exc) or "Cannot allocate memory" in str(exc):
        return MemoryError(f"reading {path}: {_first_line(exc)}")
    return SctmotError(f"{path}: not a readable safetensors file ({_first_line(exc)})")


def load_weights(name_or_path: str | Path, kinds: Iterable[str] | None = None) -> WeightsFile:
    """Read a weights file (path or bundled name), checking that it holds one of ``kinds`` (any when ``None``) and
    finite tensors; a file written with a ``base`` (:func:`save_weights`) gets the base's tensors it left out."""
    from safetensors.torch import load_file

    path, meta = read_metadata(name_or_path)
    kind, config, info = _checked(path, meta, kinds)
    try:
        tensors = load_file(str(path))
    except Exception as exc:
        raise _unreadable(path, exc) from None
    bad = next((name for name, t in tensors.items() if t.is_floating_point() and not t.isfinite().all()), None)
    if bad is not None:  # a diverged run's weights: every detection NaN, or a crash deep in the training loss
        raise SctmotError(f"{path}: weights hold NaN or inf values in {bad}")
    if "base" in meta:
        base_path = _base_path(path, meta["base"], f"{path}: made on top of {meta['base']!r}")
        if _sha256(base_path) != meta.get("base_sha256"):
            raise SctmotError(
                f"{path}: made on top of {meta['base']!r}, but {base_path} is not the file it was made with "
                "(its SHA-256 differs); use the sctmot release the file came with, or retrain it"
            )
        tensors = {**load_weights(base_path, kinds=(kind,)).tensors, **tensors}
    return WeightsFile(path, kind, config, info, tensors)


def _base_path(path: Path, base: str, what: str) -> Path:
    """A ``base`` weights name: a file beside ``path``, else a bundled file; else one error starting ``what``."""
    for candidate in (path.parent / base, path.parent / f"{base}.safetensors", bundled_weights(base)):
        if candidate.is_file():
            if candidate.resolve() == path.resolve():
                raise SctmotError(f"{what}: a weights file cannot be its own base")
            return candidate
    raise SctmotError(f"{what}: no such weights file beside it nor bundled in sctmot/weights")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _same(a: torch.Tensor, b: torch.Tensor) -> bool:
    import torch

    return a.dtype == b.dtype and a.shape == b.shape and bool(torch.equal(a, b))


def _parse(path: Path, meta: dict[str, str]) -> tuple[str, dict[str, Any], dict[str, Any]]:
    """``(kind, config, info)`` of the header metadata, in the current schema or sctmot 0.1's two older ones."""
    try:
        if meta.get("format") == FORMAT:
            return meta["kind"], json.loads(meta["config"]), json.loads(meta.get("info", "{}"))
        if meta.get("format") == "sctmot-detector":  # 0.1 detector files: provenance in a sidecar JSON
            sidecar = path.with_suffix(".json")
            info = json.loads(sidecar.read_text()) if sidecar.is_file() else {}
            info.pop("config", None)
            return "detector", json.loads(meta["config"]), info
        if "kind" in meta and "config" in meta:  # 0.1 motion files
            return meta["kind"], json.loads(meta["config"]), json.loads(meta.get("extra", "{}"))
    except (KeyError, json.JSONDecodeError) as exc:
        raise SctmotError(f"{path}: corrupt sctmot weights metadata ({_first_line(exc)})") from None
    raise SctmotError(f"{path}: not an sctmot weights file (no kind/config metadata)")


def _first_line(exc: Exception) -> str:
    return (str(exc).splitlines() or [type(exc).__name__])[0]
