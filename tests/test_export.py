"""ONNX export of SMTP and the appearance branch, the onnxruntime back-ends and the export cache."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sctmot.cli import main
from sctmot.errors import SctmotError

pytest.importorskip("onnxruntime")
pytest.importorskip("onnxscript")

SMALL = (320, 192)  # the detector's export size in these tests (a small graph exports and runs fast)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """One export cache for the module: each model is exported once (the exports take most of its time)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SCTMOT_CACHE", str(tmp_path_factory.mktemp("cache")))
        yield


@pytest.fixture(scope="module")
def smtp_onnx(cache) -> Path:
    from sctmot.export.runtime import cached_export

    return cached_export("smtp")


@pytest.fixture(scope="module")
def appearance_onnx(cache) -> Path:
    from sctmot.export.runtime import cached_export

    return cached_export("appearance-synthswarm")


def _swarm(rng: np.random.Generator, n: int, t: int, spread: float) -> tuple[np.ndarray, np.ndarray]:
    """Two swarms of ``n`` random walkers spread over ``spread`` px in the far corner of a 1920x1080 image."""
    corner = np.array([1900.0, 1070.0])
    start = corner - rng.uniform(0, 1, (2, n, 1, 2)) * np.minimum(spread, corner - 20)
    pos = np.cumsum(rng.normal(0, 3, (2, n, t, 2)), 2) + start
    mask = rng.random((2, n)) > 0.25
    mask[:, 0] = True
    return pos, mask


@pytest.mark.parametrize("n", [1, 2, 3, 7, 40])
@pytest.mark.parametrize(("spread", "atol"), [(600, 1e-4), (1880, 2e-4)])
def test_the_smtp_export_forecasts_what_pytorch_does_at_any_swarm_size(smtp_onnx, n, spread, atol):
    from sctmot.export.runtime import OnnxPredictor
    from sctmot.motion.learned import LearnedPredictor

    ref, onnx = LearnedPredictor.from_weights("smtp"), OnnxPredictor(smtp_onnx)
    assert (onnx.history, onnx.horizon, onnx.kind) == (ref.history, ref.horizon, "smtp")
    pos, mask = _swarm(np.random.default_rng(n), n, ref.history, spread)
    a, b = ref.predict(pos, mask, (1920, 1080)), onnx.predict(pos, mask, (1920, 1080))
    assert a.shape == b.shape == (2, n, ref.horizon, 2)
    # both add a float32 displacement of swarm-relative inputs to the last centre in float64: they differ by the
    # float32 rounding of the swarm's extent (1.1e-4 px per unit step at 1920 px only for a swarm across the image)
    np.testing.assert_allclose(b, a, atol=atol, rtol=0)
    assert np.all(b[~mask] == 0)


def test_the_smtp_export_agrees_with_pytorch_on_a_symmetric_formation(smtp_onnx):
    """A grid formation: each agent has several nearest neighbours at exactly the same distance, and SMTP keeps
    two; both back-ends must break the tie alike (the lower index)."""
    from sctmot.export.runtime import OnnxPredictor
    from sctmot.motion.learned import LearnedPredictor

    ref, onnx = LearnedPredictor.from_weights("smtp"), OnnxPredictor(smtp_onnx)
    grid = np.stack(np.meshgrid(np.arange(6.0), np.arange(5.0)), -1).reshape(1, -1, 1, 2) * 24.0 + [700.0, 400.0]
    steps = np.arange(ref.history, dtype=np.float64)[None, None, :, None] * [2.0, -1.0]
    pos = np.repeat(grid, ref.history, 2) + steps  # (1, 30, T, 2): the formation flies as one
    mask = np.ones((1, 30), bool)
    np.testing.assert_allclose(onnx.predict(pos, mask, (1920, 1080)), ref.predict(pos, mask, (1920, 1080)), atol=1e-4)


def test_the_eqmotion_export_forecasts_what_pytorch_does_for_hovering_uavs(cache):
    """Hovering UAVs (0.1 px jitter): EqMotion's norms ``sqrt(|v|^2 + 1e-12)`` are then set by the constant,
    which the exporter's optimiser used to drop (8.6e-4 px apart on this swarm)."""
    from sctmot.export.runtime import OnnxPredictor, cached_export
    from sctmot.motion.learned import LearnedPredictor

    ref, onnx = LearnedPredictor.from_weights("eqmotion"), OnnxPredictor(cached_export("eqmotion"))
    rng = np.random.default_rng(0)
    pos, mask = _swarm(rng, 12, ref.history, 400)
    pos[:, :6] = pos[:, :6, :1] + rng.normal(0, 0.1, (2, 6, ref.history, 2))  # half the swarm hovers
    np.testing.assert_allclose(onnx.predict(pos, mask, (1920, 1080)), ref.predict(pos, mask, (1920, 1080)), atol=1e-4)


def test_a_motion_export_of_an_earlier_format_is_refused(smtp_onnx, tmp_path):
    import json

    import onnx

    from sctmot.export.runtime import OnnxPredictor

    model = onnx.load(str(smtp_onnx))
    prop = next(p for p in model.metadata_props if p.key == "sctmot")
    meta = json.loads(prop.value)
    del meta["output"], meta["relative"]  # the absolute forecasts of exports before EXPORT_FORMAT 2
    prop.value = json.dumps(meta)
    onnx.save(model, str(tmp_path / "old.onnx"))
    with pytest.raises(SctmotError, match="earlier sctmot; export it again"):
        OnnxPredictor(tmp_path / "old.onnx")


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


def test_the_export_cache_writes_once_per_weights_file(appearance_onnx):
    from sctmot.export.runtime import cache_dir, cached_export

    assert appearance_onnx.parent == cache_dir() and appearance_onnx.is_file()
    stamp = appearance_onnx.stat().st_mtime_ns
    assert cached_export("appearance-synthswarm") == appearance_onnx
    assert appearance_onnx.stat().st_mtime_ns == stamp
    assert not [p for p in cache_dir().iterdir() if p.suffix != ".onnx"]  # no temporary file left


def test_a_damaged_cache_file_is_exported_again_and_a_cache_that_is_a_file_is_one_error(
    appearance_onnx, tmp_path, monkeypatch
):
    from sctmot.errors import SctmotError
    from sctmot.export.runtime import cache_dir, cached_export

    good = appearance_onnx.read_bytes()
    appearance_onnx.write_bytes(good[:1000])  # a disk that filled mid-copy, a crash
    try:
        assert cached_export("appearance-synthswarm") == appearance_onnx and appearance_onnx.read_bytes() == good
    finally:
        appearance_onnx.write_bytes(good)
    (tmp_path / "afile").write_text("x")
    monkeypatch.setenv("SCTMOT_CACHE", str(tmp_path / "afile"))
    with pytest.raises(SctmotError, match="SCTMOT_CACHE=.*afile is a file"):
        cache_dir()


def test_export_onnx_writes_the_kind_the_weights_file_holds(tmp_path):
    from sctmot.export.runtime import onnx_session

    out = tmp_path / "app.onnx"
    main(["export", "onnx", "--weights", "appearance-synthswarm", "--out", str(out)])
    _, meta = onnx_session(out)
    assert meta["kind"] == "appearance" and meta["config"]["parts"] == 4 and meta["fp16"] is False


def test_the_onnxruntime_pipeline_tracks_what_the_torch_one_does(cache, tmp_path):
    from sctmot.detectors import OnnxDetector
    from sctmot.export.runtime import OnnxAppearance, OnnxPredictor
    from sctmot.io.frames import MotSequenceSource
    from sctmot.pipeline import Pipeline, PipelineConfig
    from sctmot.sim import simulate_dataset

    seq = simulate_dataset(tmp_path, "synthswarm", seed=3, sequences=1, frames=12)[0]
    onnx = Pipeline(PipelineConfig(backend="onnxruntime", input_size=SMALL))
    assert isinstance(onnx.detector, OnnxDetector) and isinstance(onnx.appearance, OnnxAppearance)
    assert isinstance(onnx.tracker.motion.predictor, OnnxPredictor)
    torch_pipe = Pipeline(PipelineConfig(backend="torch", input_size=SMALL))
    runs = [list(pipe.run(MotSequenceSource(seq))) for pipe in (torch_pipe, onnx)]
    tracked = 0
    for a, b in zip(*runs, strict=True):
        assert a.tracks.shape == b.tracks.shape
        np.testing.assert_allclose(b.tracks, a.tracks, atol=0.02)  # MOT-file precision: boxes to 0.01 px
        tracked += len(a.tracks)
    assert tracked > 0


def test_detect_on_onnxruntime_writes_the_torch_detections(cache, tmp_path):
    from sctmot.io.mot import read_det
    from sctmot.sim import simulate_dataset

    seq = simulate_dataset(tmp_path / "data", "mini", seed=4, sequences=1, frames=4)[0]
    for backend in ("torch", "onnxruntime"):
        main(["detect", "--seqs", str(seq), "--out", str(tmp_path / backend), "--input", "320x192",
              "--backend", backend])  # fmt: skip
    a, b = (read_det(tmp_path / x / f"{seq.name}.txt") for x in ("torch", "onnxruntime"))
    assert len(a) == len(b) > 0
    np.testing.assert_allclose(b.boxes, a.boxes, atol=0.011)  # 0.01 px: the file's precision
    np.testing.assert_allclose(b.score, a.score, atol=2e-4)


def test_the_onnxruntime_backend_refuses_a_fused_detector_and_unknown_backends():
    from sctmot.pipeline import Pipeline, PipelineConfig

    with pytest.raises(SctmotError, match="runs unfused detector weights"):
        Pipeline(PipelineConfig(backend="onnxruntime", fusion="tgstff"))
    with pytest.raises(SctmotError, match="auto, torch or onnxruntime"):
        Pipeline(PipelineConfig(backend="tensorrt"))


def test_auto_is_onnxruntime_with_the_export_extra_else_torch(monkeypatch):
    import importlib.util

    from sctmot.export.runtime import resolve_backend

    assert resolve_backend("auto") == "onnxruntime"  # this environment has the export extra
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "onnxruntime" else real(name))
    assert resolve_backend("auto") == "torch" and resolve_backend("onnxruntime") == "onnxruntime"


def test_auto_runs_a_fused_detector_in_torch_and_the_rest_on_onnxruntime(cache):
    from sctmot.detectors import SctmotDetector
    from sctmot.export.runtime import OnnxAppearance
    from sctmot.pipeline import Pipeline, PipelineConfig

    pipe = Pipeline(PipelineConfig(fusion="tgstff", input_size=SMALL))  # backend auto, the default
    assert isinstance(pipe.detector, SctmotDetector) and pipe.detector.uses_priors
    assert isinstance(pipe.appearance, OnnxAppearance)


def test_onnxruntime_sessions_do_not_spin():
    from sctmot.threads import ort_session_options

    opts = ort_session_options(2)
    assert opts.intra_op_num_threads == 2 and opts.inter_op_num_threads == 1
    assert opts.get_session_config_entry("session.intra_op.allow_spinning") == "0"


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


def test_an_export_cache_that_cannot_be_made_is_one_error_before_the_note(tmp_path, monkeypatch, capsys):
    """SCTMOT_CACHE under a file failed after "note: exporting ..." with an error naming neither the variable nor
    the place; `~/x` made a folder literally named "~" (audit 5, LE3 and SA5)."""
    pytest.importorskip("onnx")
    from sctmot.errors import SctmotError
    from sctmot.export.runtime import cache_dir, cached_export

    (tmp_path / "file").write_text("")
    monkeypatch.setenv("SCTMOT_CACHE", str(tmp_path / "file" / "sub"))
    with pytest.raises(SctmotError, match=r"SCTMOT_CACHE=.*file/sub: cannot keep exported models .*Not a directory"):
        cached_export("smtp")
    assert "note:" not in capsys.readouterr().err
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.setenv("SCTMOT_CACHE", "~/cache")
    assert cache_dir() == tmp_path / "home" / "cache" / "onnx"
