"""Where weights files are found: a path, or the name of a file bundled in ``sctmot/weights``.

The detector and the learned motion predictors resolve their ``--weights`` the same way, so a
bundled file can be named without its folder or suffix anywhere a weights file is asked for.

Example:
    >>> resolve_weights("smtp").name
    'smtp.safetensors'
    >>> bundled_weights("detector-nano-synthswarm").is_file()
    True
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from sctmot.errors import SctmotError

__all__ = ["BUNDLED_DIR", "bundled_weights", "resolve_weights"]

BUNDLED_DIR = Path(str(resources.files("sctmot") / "weights"))


def bundled_weights(name: str) -> Path:
    """The path of bundled file ``name`` (``.safetensors`` added when missing); it may not exist."""
    stem = name if name.endswith(".safetensors") else f"{name}.safetensors"
    return BUNDLED_DIR / stem


def resolve_weights(name_or_path: str | Path) -> Path:
    """An existing file, else, for a bare name (no folder), the bundled file of that name; else a clear error.

    A missing path with a folder never falls back to a bundled file of the same name
    (``runs/x/detector-nano-synthswarm.safetensors`` must not silently load the bundled detector).
    """
    path = Path(name_or_path)
    if path.is_file():
        return path
    if path.parent == Path("."):
        bundled = bundled_weights(path.name)
        if bundled.is_file():
            return bundled
        raise SctmotError(f"{name_or_path}: no such weights file (nor a bundled one in sctmot/weights)")
    raise SctmotError(f"{name_or_path}: no such weights file")
