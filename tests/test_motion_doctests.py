"""The docstring examples of the motion modules run and print what they claim."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = [
    "sctmot.motion.base",
    "sctmot.motion.cv",
    "sctmot.motion.kalman",
    "sctmot.motion.windows",
    "sctmot.motion.forecast",
    "sctmot.motion.learned",
    "sctmot.models.smtp",
    "sctmot.models.eqmotion",
    "sctmot.train.motion",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
