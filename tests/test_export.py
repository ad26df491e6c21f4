"""ONNX export of SMTP and the appearance branch, the onnxruntime back-ends and the export cache."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sctmot.cli import main
from sctmot.errors import SctmotError

pytest.importorskip("onnxruntime")
pytest.importorskip("onnxscript")


@pytest.fixture(scope="module")
def smtp_onnx(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("export") / "smtp.onnx"
    main(["export", "onnx", "--weights", "smtp", "--out", str(out)])
    return out


@pytest.fixture(scope="module")
def appearance_onnx(tmp_path_factory) -> Path:
    from sctmot.export.onnx import export_onnx

    return export_onnx("appearance-synthswarm", tmp_path_factory.mktemp("export") / "app.onnx")


def _swarm(rng: np.random.Generator, n: int, t: int) -> tuple[np.ndarray, np.ndarray]:
    pos = np.cumsum(rng.normal(0, 3, (2, n, t, 2)), 2) + rng.uniform(100, 1800, (2, n, 1, 2))
    mask = rng.random((2, n)) > 0.25
    mask[:, 0] = True
    return pos, mask


@pytest.mark.parametrize("n", [1, 2, 3, 7, 40])
def test_the_smtp_export_forecasts_what_pytorch_does_at_any_swarm_size(smtp_onnx, n):
    from sctmot.export.runtime import OnnxPredictor
    from sctmot.motion.learned import LearnedPredictor

    ref, onnx = LearnedPredictor.from_weights("smtp"), OnnxPredictor(smtp_onnx)
    assert (onnx.history, onnx.horizon, onnx.kind) == (ref.history, ref.horizon, "smtp")
    pos, mask = _swarm(np.random.default_rng(n), n, ref.history)
    a, b = ref.predict(pos, mask, (1920, 1080)), onnx.predict(pos, mask, (1920, 1080))
    assert a.shape == b.shape == (2, n, ref.horizon, 2)
    # float32 in normalised units: one rounding step of a coordinate near 1 is 1.1e-4 px at 1920 px
    np.testing.assert_allclose(b, a, atol=2e-3, rtol=0)
    assert np.all(b[~mask] == 0)


def test_the_appearance_export_embeds_what_pytorch_does(appearance_onnx):
    from sctmot.export.runtime import OnnxAppearance
    from sctmot.models.appearance import load_appearance

    rng = np.random.default_rng(0)
    image = rng.integers(0, 255, (240, 320, 3), dtype=np.uint8)
    boxes = np.array([[10, 12, 30, 28], [100, 50, 104, 53], [300, 200, 330, 250.0]])
    ref, onnx = load_appearance("appearance-synthswarm"), OnnxAppearance(appearance_onnx)
    a, b = ref.embed(image, boxes), onnx.embed(image, boxes)
    assert a.shape == b.shape == (3, ref.config.parts, ref.config.dim)
    np.testing.assert_allclose(b, a, atol=1e-5)
    assert onnx.embed(image, np.zeros((0, 4))).shape == (0, ref.config.parts, ref.config.dim)


def test_fp16_exports_keep_float32_inputs_and_outputs(tmp_path):
    from sctmot.export.onnx import export_onnx
    from sctmot.export.runtime import OnnxAppearance
    from sctmot.models.appearance import load_appearance

    path = export_onnx("appearance-synthswarm", tmp_path / "app16.onnx", fp16=True)
    rng = np.random.default_rng(1)
    image = rng.integers(0, 255, (120, 160, 3), dtype=np.uint8)
    boxes = np.array([[10, 12, 30, 28], [60, 50, 90, 80.0]])
    a, b = load_appearance("appearance-synthswarm").embed(image, boxes), OnnxAppearance(path).embed(image, boxes)
    assert b.dtype == np.float32
    assert (a * b).sum(-1).min() > 0.995  # unit part vectors: cosine to the float32 ones


def test_the_export_cache_writes_once_per_weights_file(tmp_path, monkeypatch):
    from sctmot.export.runtime import cache_dir, cached_export

    monkeypatch.setenv("SCTMOT_CACHE", str(tmp_path))
    first = cached_export("appearance-synthswarm")
    assert first.parent == cache_dir() == tmp_path / "onnx" and first.is_file()
    stamp = first.stat().st_mtime_ns
    assert cached_export("appearance-synthswarm") == first and first.stat().st_mtime_ns == stamp
    assert [p.name for p in first.parent.iterdir()] == [first.name]  # no temporary file left


def test_export_refuses_what_it_cannot_write(tmp_path, capsys):
    (tmp_path / "dir.onnx").mkdir()
    with pytest.raises(SystemExit) as e:
        main(["export", "onnx", "--weights", "smtp", "--out", str(tmp_path / "dir.onnx")])
    assert e.value.code == 2
    with pytest.raises(SystemExit) as e:
        main(["export", "onnx", "--weights", "smtp", "--out", str(tmp_path / "x.onnx"), "--input", "320x192"])
    assert e.value.code == 2 and "applies to detectors" in capsys.readouterr().err
    with pytest.raises(SctmotError, match="not a motion model"):
        from sctmot.export.runtime import OnnxPredictor

        OnnxPredictor(_foreign_onnx(tmp_path))


def _foreign_onnx(tmp_path: Path) -> Path:
    import onnx
    from onnx import TensorProto, helper

    graph = helper.make_graph(
        [helper.make_node("Identity", ["x"], ["y"])], "g",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1])],
    )  # fmt: skip
    path = tmp_path / "foreign.onnx"
    onnx.save(helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)]), str(path))
    return path
