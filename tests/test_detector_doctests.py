"""The docstring examples of the detector modules run and hold."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = [
    "sctmot.models.detector",
    "sctmot.models.detector.blocks",
    "sctmot.models.detector.backbone",
    "sctmot.models.detector.neck",
    "sctmot.models.detector.head",
    "sctmot.models.detector.boxes",
    "sctmot.models.detector.assign",
    "sctmot.models.detector.loss",
    "sctmot.models.detector.postprocess",
    "sctmot.models.detector.model",
    "sctmot.models.detector.weights",
    "sctmot.models.detector.data",
    "sctmot.models.detector.evaluate",
    "sctmot.models.detector.bench",
    "sctmot.models.fusion",
    "sctmot.train.engine",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0
