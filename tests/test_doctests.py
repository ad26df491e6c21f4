"""Every module's docstring examples run and print what they claim (found by walking the package)."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import sctmot

#: Modules whose examples need an optional extra; they run when it is installed.
NEEDS = {"sctmot.tracking.baselines": ("boxmot", "trackers")}


def _modules() -> list[str]:
    return sorted(m.name for m in pkgutil.walk_packages(sctmot.__path__, "sctmot.") if m.name != "sctmot.__main__")


@pytest.mark.parametrize("name", _modules())
def test_docstring_examples(name: str) -> None:
    for extra in NEEDS.get(name, ()):
        pytest.importorskip(extra)
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0


def test_the_walk_finds_the_modules_with_examples() -> None:
    """A broken walk (no module found) must not pass silently."""
    names = _modules()
    assert {"sctmot.registry", "sctmot.motion.geometry", "sctmot.tracking.tracker", "sctmot.io.weights"} <= set(names)
