"""Bring-your-own detectors: ONNX export round trip, onnxruntime detector, callables, the registry."""

from __future__ import annotations

import warnings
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
    with pytest.raises(SctmotError, match="the detector returned an array of shape \\(2, 3\\), expected"):
        CallableDetector(lambda img: np.zeros((2, 3))).detect(np.zeros((8, 8, 3), np.uint8))


def test_a_missing_or_broken_onnx_file_is_one_error(tmp_path):
    pytest.importorskip("onnxruntime")
    with pytest.raises(SctmotError, match="no such ONNX file"):
        build_detector(tmp_path / "none.onnx")
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"not a graph")
    with pytest.raises(SctmotError, match="not a usable ONNX model"):
        build_detector(bad)


def _graph(
    path: Path,
    inputs: list[tuple[str, int, list[int | str]]],
    out_shape: list[int],
    out: np.ndarray | None = None,
    meta: str | None = None,
) -> Path:
    """An ONNX file with these inputs (name, element type, shape; a str is a symbolic side) whose one output is the
    constant ``out`` (default zeros) of ``out_shape``, with ``meta`` as its ``sctmot`` metadata when given."""
    import onnx
    from onnx import TensorProto, helper

    out = np.zeros(out_shape) if out is None else out
    value = helper.make_tensor("v", TensorProto.FLOAT, out_shape, out.reshape(-1).tolist())
    node = helper.make_node("Constant", [], ["output"], value=value)
    graph = helper.make_graph(
        [node], "g", [helper.make_tensor_value_info(n, t, s) for n, t, s in inputs],
        [helper.make_tensor_value_info("output", TensorProto.FLOAT, out_shape)],
    )  # fmt: skip
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], ir_version=8)
    if meta is not None:
        model.metadata_props.add(key="sctmot", value=meta)
    onnx.save(model, str(path))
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
    assert build_detector(path, input_size=(64, 64)).input_size == (64, 64)  # its own size
    with pytest.raises(SctmotError, match="input size is fixed at 64x64; input_size \\(--input\\) 640x640 differs"):
        build_detector(path, input_size=(640, 640))


def test_a_pipeline_takes_a_python_function_as_detector():
    from sctmot.pipeline import Pipeline, PipelineConfig
    from sctmot.tracking import TrackerConfig

    box = np.array([[10.0, 10, 20, 20, 0.9]])
    pipe = Pipeline(PipelineConfig(tracker=TrackerConfig(predictor="cv", min_hits=1)), detector=lambda img: box)
    outs = [pipe.step(np.zeros((48, 64, 3), np.uint8)) for _ in range(3)]
    assert outs[-1].tracks[:, 4].tolist() == [1.0]


def test_build_detector_names_detector_for_a_spec_of_another_type():
    for spec in (5, None, 2.5, object()):
        with pytest.raises(TypeError, match="detector must be a weights path or bundled name, an .onnx/.pt file, a "
                                            f"FrameDetector or a callable, got {type(spec).__name__}"):  # fmt: skip
            build_detector(spec)


class _Custom:
    """A user's detector object: ``detect`` returns ``out``; ``uses_priors`` only when given."""

    def __init__(self, out, **attrs) -> None:
        self.out = out
        self.__dict__.update(attrs)

    def detect(self, image, priors=None):
        return self.out


def test_a_detector_object_without_uses_priors_runs_and_one_that_reads_priors_is_refused():
    det = build_detector(_Custom(np.array([[1.0, 1, 5, 5, 0.9]])))
    assert not det.uses_priors
    assert det.detect(np.zeros((8, 8, 3), np.uint8))[0].tolist() == [[1.0, 1, 5, 5]]
    with pytest.raises(TypeError, match="detector _Custom has uses_priors = True: only sctmot's own detector"):
        build_detector(_Custom(None, uses_priors=True))


BOXES = np.array([[0.0, 0, 4, 4], [1, 1, 5, 5]])


@pytest.mark.parametrize(
    ("out", "got"),
    [
        ((BOXES, [0.9]), "boxes: an array of shape \\(2, 4\\), scores: an array of shape \\(1,\\)"),
        ((np.ones((2, 5)), [0.9, 0.8]), "boxes: an array of shape \\(2, 5\\), scores: an array of shape \\(2,\\)"),
        ({"boxes": BOXES}, "a dict"),
        ("boxes", "a str"),
        (None, "None"),
        ((BOXES, [0.9, 0.8], "extra"), "a tuple of 3"),
        (np.zeros((2, 4)), "an array of shape \\(2, 4\\)"),
        (np.zeros((2, 3)), "an array of shape \\(2, 3\\)"),
        (({"a": 1}, [0.9]), "boxes: a dict, scores: an array of shape \\(1,\\)"),
    ],
)
@pytest.mark.parametrize("wrap", ["callable", "object"])
def test_what_a_user_detector_returns_is_checked_on_every_frame(out, got, wrap):
    det = build_detector((lambda img: out) if wrap == "callable" else _Custom(out, uses_priors=False))
    with pytest.raises(SctmotError, match=f"the detector returned {got}, expected \\(boxes \\(N, 4\\), scores"):
        det.detect(np.zeros((8, 8, 3), np.uint8))


@pytest.mark.parametrize(
    "out",
    [
        (BOXES.tolist(), (0.9, 0.8)),
        [[0.0, 0, 4, 4, 0.9], [1, 1, 5, 5, 0.8]],
        ((0.0, 0, 4, 4, 0.9, 3), (1, 1, 5, 5, 0.8, 3)),  # two rows with a class column
        np.hstack([BOXES, [[0.9], [0.8]], np.zeros((2, 2))]),  # rows of 7: score, then class and more
        (BOXES, np.array([[0.9], [0.8]])),  # scores as a column
        "torch",
    ],
)
def test_a_user_detector_may_return_lists_tuples_and_tensors_that_require_grad(out):
    import torch

    if isinstance(out, str):  # "torch"
        out = (torch.tensor(BOXES, requires_grad=True), torch.tensor([0.9, 0.8], requires_grad=True))
    boxes, scores = build_detector(_Custom(out)).detect(np.zeros((8, 8, 3), np.uint8))
    np.testing.assert_allclose(boxes, BOXES)
    np.testing.assert_allclose(scores, [0.9, 0.8], rtol=1e-6)


@pytest.mark.parametrize(
    ("meta", "field"),
    [
        ("not json{", "not JSON"),
        ("[1, 2]", "a JSON list, not an object"),
        ('{"input_size": "ab"}', "input_size = 'ab' must be"),
        ('{"input_size": [0, 0]}', "input_size = \\[0, 0\\] must be"),
        ('{"input_size": [-64, 64]}', "input_size = \\[-64, 64\\] must be"),
        ('{"scale": "x"}', "scale = 'x' must be a number > 0"),
        ('{"max_det": 2.5}', "max_det = 2.5 must be"),
    ],
)
def test_malformed_sctmot_metadata_of_an_onnx_file_is_one_error_naming_the_field(tmp_path, meta, field):
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnx")
    path = _graph(tmp_path / "m.onnx", [("images", 1, [1, 3, 64, 64])], [1, 100, 6], meta=meta)
    with pytest.raises(SctmotError, match=f"m.onnx: its sctmot metadata is not valid \\({field}"):
        build_detector(path)


def test_an_onnx_model_that_outputs_only_nan_is_refused_when_loaded(tmp_path):
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnx")
    path = _graph(tmp_path / "nan.onnx", [("images", 1, [1, 3, 64, 64])], [1, 10, 6], np.full((1, 10, 6), np.nan))
    with pytest.raises(SctmotError, match="nan.onnx: every output row of the model is NaN or infinite"):
        build_detector(path)


def test_nan_inf_and_empty_boxes_of_an_onnx_model_are_dropped_with_one_warning(tmp_path):
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnx")
    rows = np.array([[32.0, 32, 8, 8, 0.9, 1], [np.nan, 10, 8, 8, 0.9, 1], [10, 10, np.inf, 8, 0.9, 1],
                     [50, 50, -8, 8, 0.9, 1], [50, 50, 8, 8, np.nan, 1], *[[0.0] * 6] * 5])  # fmt: skip
    path = _graph(tmp_path / "bad.onnx", [("images", 1, [1, 3, 64, 64])], [1, 10, 6], rows[None])
    with pytest.warns(UserWarning, match="bad.onnx: the model output 3 rows with NaN or infinite values and 1 boxes"):
        det = build_detector(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # shown once per detector
        boxes, scores = det.detect(np.zeros((64, 64, 3), np.uint8))
    assert boxes.tolist() == [[28.0, 28.0, 36.0, 36.0]] and scores.tolist() == pytest.approx([0.9])


def test_an_onnx_model_of_dynamic_size_runs_at_the_input_size_given(tmp_path):
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnx")
    rows = np.zeros((1, 10, 6))
    rows[0, 0] = [32.0, 32, 8, 8, 0.9, 1]
    path = _graph(tmp_path / "dyn.onnx", [("images", 1, [1, 3, "h", "w"])], [1, 10, 6], rows)
    with pytest.raises(SctmotError, match="input size is not fixed: give one \\(--input WxH"):
        build_detector(path)
    with pytest.raises(SctmotError, match="input_size = \\(63, 64\\) must be \\(W, H\\), positive multiples of 32"):
        build_detector(path, input_size=(63, 64))
    det = build_detector(path, input_size=(64, 64))
    assert det.input_size == (64, 64)
    assert det.detect(np.zeros((128, 128, 3), np.uint8))[0].tolist() == [[56.0, 56.0, 72.0, 72.0]]
