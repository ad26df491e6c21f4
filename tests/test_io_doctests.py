"""The docstring examples of the foundation modules run and print what they claim."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = [
    "sctmot.io.mot",
    "sctmot.io.frames",
    "sctmot.io.weights",
    "sctmot.boxes",
    "sctmot.eval.mot_metrics",
    "sctmot.eval.perturb",
    "sctmot.cli.eval_cmd",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
