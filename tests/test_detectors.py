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


def _graph(path: Path, inputs: list[tuple[str, int, list[int]]], out_shape: list[int]) -> Path:
    """An ONNX file with these inputs (name, element type, shape) whose one output is a constant of ``out_shape``."""
    import onnx
    from onnx import TensorProto, helper

    value = helper.make_tensor("v", TensorProto.FLOAT, out_shape, np.zeros(int(np.prod(out_shape))).tolist())
    node = helper.make_node("Constant", [], ["output"], value=value)
    graph = helper.make_graph(
        [node], "g", [helper.make_tensor_value_info(n, t, s) for n, t, s in inputs],
        [helper.make_tensor_value_info("output", TensorProto.FLOAT, out_shape)],
    )  # fmt: skip
    onnx.save(helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], ir_version=8), str(path))
    return path


@pytest.mark.parametrize(
    ("inputs", "out_shape", "message"),
    [
        ([("images", 1, [1, 3, 64, 64])], [1, 100, 4], "expected a \\(1, A, 5 \\+ C\\)"),  # boxes, no score
        ([("images", 1, [1, 3, 64, 64])], [1, 4, 100], "expected a \\(1, A, 5 \\+ C\\)"),
        ([("images", 1, [1, 3, 64, 64]), ("aux", 1, [1, 2])], [1, 100, 6], "expected one float32 image input"),
        ([("images", 1, [3, 64])], [1, 100, 6], "expected one float32 image input"),
        ([("images", 2, [1, 3, 64, 64])], [1, 100, 6], "expected one float32 image input"),  # uint8
        ([("images", 1, [1, 64, 64, 3])], [1, 100, 6], "expected one float32 image input"),  # NHWC
        ([("images", 1, [2, 3, 64, 64])], [1, 100, 6], "expected one float32 image input"),  # batch 2
    ],
)
def test_an_onnx_graph_of_another_shape_is_one_error_when_loaded(tmp_path, inputs, out_shape, message):
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnx")
    with pytest.raises(SctmotError, match=message):
        build_detector(_graph(tmp_path / "g.onnx", inputs, out_shape))


def test_an_input_size_for_an_onnx_graph_is_an_error(tmp_path):
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnx")
    path = _graph(tmp_path / "g.onnx", [("images", 1, [1, 3, 64, 64])], [1, 100, 6])
    assert build_detector(path).detect(np.zeros((48, 80, 3), np.uint8))[0].shape == (0, 4)  # zero scores: none kept
    with pytest.raises(SctmotError, match="--input 640x640: only our detector"):
        build_detector(path, input_size=(640, 640))


def test_a_pipeline_takes_a_python_function_as_detector():
    from sctmot.pipeline import Pipeline, PipelineConfig
    from sctmot.tracking import TrackerConfig

    box = np.array([[10.0, 10, 20, 20, 0.9]])
    pipe = Pipeline(PipelineConfig(tracker=TrackerConfig(predictor="cv", min_hits=1)), detector=lambda img: box)
    outs = [pipe.step(np.zeros((48, 64, 3), np.uint8)) for _ in range(3)]
    assert outs[-1].tracks[:, 4].tolist() == [1.0]
