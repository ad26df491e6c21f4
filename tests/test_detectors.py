"""Bring-your-own detectors: ONNX export round trip, onnxruntime detector, callables, the registry."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sctmot.cli import main
from sctmot.detectors import DETECTORS, CallableDetector, SctmotDetector, build_detector, detector_kind
from sctmot.errors import SctmotError
from sctmot.io.frames import MotSequenceSource
from sctmot.sim import simulate_dataset


@pytest.fixture(scope="module")
def clip(tmp_path_factory) -> Path:
    return simulate_dataset(tmp_path_factory.mktemp("clip"), "mini", seed=2, sequences=1, frames=6)[0]


@pytest.fixture(scope="module")
def onnx_file(tmp_path_factory) -> Path:
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnxscript")
    out = tmp_path_factory.mktemp("onnx") / "det.onnx"
    main(["export", "onnx", "--out", str(out), "--input", "320x192"])
    return out


def test_the_onnx_export_detects_what_the_pytorch_detector_does(clip, onnx_file):
    onnx = build_detector(onnx_file)
    torch_det = SctmotDetector(input_size=(320, 192))
    compared = 0
    for _, img in MotSequenceSource(clip):
        (a, sa), (b, sb) = torch_det.detect(img), onnx.detect(img)
        assert len(a) == len(b)
        np.testing.assert_allclose(a, b, atol=0.01)
        np.testing.assert_allclose(sa, sb, atol=1e-4)
        compared += len(a)
    assert compared > 0 and not onnx.uses_priors


def test_track_runs_an_onnx_detector(clip, onnx_file, tmp_path):
    main(["track", str(clip), "--out", str(tmp_path), "--detector", str(onnx_file), "--predictor", "cv"])
    assert (tmp_path / f"{clip.name}.txt").read_text()


def test_detectors_are_built_by_spec():
    assert detector_kind("a/b.onnx") == "onnx" and detector_kind("x.pt") == "ultralytics"
    assert {"sctmot", "onnx", "ultralytics"} <= set(DETECTORS.names())
    fn = build_detector(lambda img: np.zeros((0, 5)))
    assert isinstance(fn, CallableDetector) and fn.detect(np.zeros((8, 8, 3), np.uint8))[0].shape == (0, 4)
    with pytest.raises(SctmotError, match="must return"):
        CallableDetector(lambda img: np.zeros((2, 3))).detect(np.zeros((8, 8, 3), np.uint8))


def test_a_missing_or_broken_onnx_file_is_one_error(tmp_path):
    pytest.importorskip("onnxruntime")
    with pytest.raises(SctmotError, match="no such ONNX file"):
        build_detector(tmp_path / "none.onnx")
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"not a graph")
    with pytest.raises(SctmotError, match="not a usable ONNX model"):
        build_detector(bad)


def test_a_pipeline_takes_a_python_function_as_detector():
    from sctmot.pipeline import Pipeline, PipelineConfig
    from sctmot.tracking import TrackerConfig

    box = np.array([[10.0, 10, 20, 20, 0.9]])
    pipe = Pipeline(PipelineConfig(tracker=TrackerConfig(predictor="cv", min_hits=1)), detector=lambda img: box)
    outs = [pipe.step(np.zeros((48, 64, 3), np.uint8)) for _ in range(3)]
    assert outs[-1].tracks[:, 4].tolist() == [1.0]
