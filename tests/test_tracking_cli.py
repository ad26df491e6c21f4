"""``sctmot track`` and ``sctmot bench backend`` end to end on small synthetic sequences; baseline adapters."""

from __future__ import annotations

import importlib.util
import json

import numpy as np
import pytest

from _cli_helpers import run_cli
from _tracking_helpers import gt_frames, linear_scene
from sctmot.cli import main
from sctmot.config import parse_overrides, with_overrides
from sctmot.errors import SctmotError
from sctmot.io import MotTable, read_results, write_det
from sctmot.tracking import TrackerConfig

HAS_BOXMOT = importlib.util.find_spec("boxmot") is not None


def det_table(gt: MotTable, score: float = 0.9) -> MotTable:
    return MotTable.from_arrays(gt.frame, -np.ones(len(gt)), gt.boxes, np.full(len(gt), score))


@pytest.fixture
def dataset(tmp_path, write_mot_seq):
    """Two synthetic sequences (gt) and perfect detection files for them."""
    scenes = {
        "SYN-A": linear_scene([(40, 40), (200, 150)], [(2, 1), (-1, 1.5)], 30),
        "SYN-B": linear_scene([(60, 200), (250, 60), (150, 100)], [(3, -1), (-2, 2), (0.5, 0.5)], 25),
    }
    for name, gt in scenes.items():
        write_mot_seq(gt, name=name, size=(320, 240))
        write_det(det_table(gt), tmp_path / "det" / f"{name}.txt")
    return tmp_path / "gt", tmp_path / "det", scenes


def test_track_writes_results_for_every_sequence(dataset, tmp_path, capsys):
    gt_root, det_dir, scenes = dataset
    out = tmp_path / "res"
    try:
        main(["track", "--seqs", str(gt_root), "--detections", str(det_dir), "--out", str(out), "--predictor", "cv",
              "--config", "tracker-raw"])  # fmt: skip
    except SystemExit as exc:
        assert exc.code == 0
    assert "tracked 2 sequence(s) on their detections, 55 frames" in capsys.readouterr().out
    for name, gt in scenes.items():
        res = read_results(out / f"{name}.txt")
        assert len(res) == len(gt)  # every object present from frame 1: all reported
        assert sorted(np.unique(res.ids).tolist()) == list(range(1, len(np.unique(gt.ids)) + 1))
        np.testing.assert_allclose(res.sorted().boxes, gt.sorted().boxes, atol=0.01)


@pytest.mark.parametrize(
    ("flags", "note"),
    [
        (["--cmc", "sparse", "--no-appearance"], "tracked without CMC, which"),
        (["--cmc", "none", "--appearance", "appearance-synthswarm"], "tracked without appearance, which"),
        (["--cmc", "none", "--no-appearance"], None),
    ],
)
def test_track_says_when_sequences_without_frames_run_without_cmc_or_appearance(flags, note, dataset, tmp_path, capsys):
    gt_root, det_dir, _ = dataset
    args = ["track", "--seqs", str(gt_root), "--detections", str(det_dir), "--out", str(tmp_path / "r")]
    assert run_cli([*args, "--predictor", "cv", *flags]) == 0
    out = capsys.readouterr().out
    assert ("note: 2 sequence(s) have no frames" in out) == (note is not None)
    assert note is None or note in out


def test_track_reads_seq_det_when_no_detections_given(dataset, tmp_path):
    gt_root, det_dir, _ = dataset
    for name in ("SYN-A", "SYN-B"):
        (gt_root / name / "det").mkdir()
        (gt_root / name / "det" / "det.txt").write_text((det_dir / f"{name}.txt").read_text())
    try:
        main(["track", "--seqs", str(gt_root), "--out", str(tmp_path / "r"), "--predictor", "kalman"])
    except SystemExit as exc:
        assert exc.code == 0
    assert (tmp_path / "r" / "SYN-B.txt").is_file()


def test_track_errors_are_one_line(dataset, tmp_path, capsys):
    gt_root, det_dir, _ = dataset
    (det_dir / "SYN-B.txt").unlink()
    args = ["track", "--seqs", str(gt_root), "--detections", str(det_dir), "--out", str(tmp_path / "r")]
    code = run_cli([*args, "--predictor", "cv"])
    assert code == 2 and "SYN-B.txt: no detection file for sequence SYN-B" in capsys.readouterr().err
    code = run_cli(["track", "--seqs", str(gt_root), "--out", str(tmp_path / "r"), "--predictor", "nope"])
    assert code == 2 and "unknown motion predictor 'nope'" in capsys.readouterr().err


def test_bench_backend_table_and_json(dataset, tmp_path, capsys):
    gt_root, det_dir, _ = dataset
    trackers = "sctmot+cv,sctmot+kalman" + (",bytetrack,ocsort" if HAS_BOXMOT else "")
    out = tmp_path / "bench.json"
    try:
        main(["bench", "backend", "--gt", str(gt_root), "--detections", str(det_dir), "--trackers", trackers,
              "--config", "tracker-raw", "--json", str(out)])  # fmt: skip
    except SystemExit as exc:
        assert exc.code == 0
    text = capsys.readouterr().out
    assert "| sctmot+cv | 100.00 |" in text and "x ByteTrack" in text
    doc = json.loads(out.read_text())
    rows = {r["tracker"]: r for r in doc["rows"]}
    assert rows["sctmot+kalman"]["HOTA"] == pytest.approx(100.0) and rows["sctmot+kalman"]["IDSW"] == 0
    assert doc["sequences"] == ["SYN-A", "SYN-B"] and doc["frames"] == 55
    if HAS_BOXMOT:
        assert rows["bytetrack"]["time_ratio"] == pytest.approx(1.0)
        assert rows["sctmot+cv"]["time_ratio"] > 0
    else:
        assert rows["sctmot+cv"]["time_ratio"] is None


def test_bench_backend_tuning_adds_tuned_rows(dataset, tmp_path, monkeypatch, capsys):
    gt_root, det_dir, _ = dataset
    from sctmot.tracking import SCTTracker

    monkeypatch.setattr(SCTTracker, "search_space", {"high_thresh": [0.5, 0.95]})
    out = tmp_path / "bench.json"
    args = ["bench", "backend", "--gt", str(gt_root), "--detections", str(det_dir), "--trackers", "sctmot+cv"]
    try:
        main([*args, "--tune-on", str(gt_root), "--tune-presets", "easy", "--json", str(out)])
    except SystemExit as exc:
        assert exc.code == 0
    doc = json.loads(out.read_text())
    grid = doc["tuned"]["sctmot"]["grid"]
    assert [g["params"] for g in grid] == [{"high_thresh": 0.5}, {"high_thresh": 0.95}]
    # perturbed scores are mostly < 0.95, so the 0.95 threshold must lose
    assert grid[0]["mean_HOTA"] > grid[1]["mean_HOTA"] and doc["tuned"]["sctmot"]["params"] == {"high_thresh": 0.5}
    assert [r["tracker"] for r in doc["rows"]] == ["sctmot+cv", "sctmot+cv (tuned)"]
    # reuse the tuned parameters without tuning again
    try:
        main([*args, "--params-from", str(out), "--tune-seqs", "99"])
    except SystemExit as exc:
        assert exc.code == 0
    printed = capsys.readouterr().out
    assert "sctmot+cv (tuned)" in printed
    # the note states how the reused parameters were searched (from the JSON), not the current --tune-* flags
    assert "tuned sctmot: {'high_thresh': 0.5} (presets easy, 2 sequences)" in printed


def test_bench_backend_unknown_tracker(dataset, capsys):
    gt_root, det_dir, _ = dataset
    code = run_cli(["bench", "backend", "--gt", str(gt_root), "--detections", str(det_dir), "--trackers", "nope"])
    assert code == 2 and "unknown tracker 'nope'" in capsys.readouterr().err


def test_config_dotted_overrides():
    items = ["spatial.sigma=2.5", "window = 20", "weights=null"]
    cfg = with_overrides(TrackerConfig(), parse_overrides(items, "--set"))
    assert cfg.spatial.sigma == 2.5 and cfg.window == 20 and cfg.weights is None
    assert cfg.spatial.gate == TrackerConfig().spatial.gate  # the other nested fields keep their values
    with pytest.raises(SctmotError, match="unknown field"):
        with_overrides(TrackerConfig(), {"spatial.sigmaa": 1.0})
    with pytest.raises(SctmotError, match="names no nested config field"):
        with_overrides(TrackerConfig(), {"window.x": 1})
    with pytest.raises(SctmotError, match="expected KEY=VALUE"):
        parse_overrides(["sigma"], "--set")
    with pytest.raises(SctmotError, match="spatial.sigma: expected a value like 0.6, got 'wide'"):
        with_overrides(TrackerConfig(), parse_overrides(["spatial.sigma=wide"], "--set"))
    with pytest.raises(SctmotError, match="window: expected a value like 16, got 16.5"):
        with_overrides(TrackerConfig(), {"window": 16.5})
    assert with_overrides(TrackerConfig(), {"spatial.sigma": 1}).spatial.sigma == 1.0  # ints promote to floats


def test_track_set_overrides_the_config(dataset, tmp_path, capsys):
    gt_root, det_dir, _ = dataset
    args = ["track", "--seqs", str(gt_root), "--detections", str(det_dir), "--predictor", "cv",
            "--config", "tracker-raw"]  # fmt: skip
    assert run_cli([*args, "--out", str(tmp_path / "a")]) == 0
    ignore_all = ["--set", "low_thresh=0.95", "--set", "high_thresh=0.95"]  # the detections score 0.9
    assert run_cli([*args, "--out", str(tmp_path / "b"), *ignore_all]) == 0
    assert len(read_results(tmp_path / "a" / "SYN-A.txt")) > 0
    assert len(read_results(tmp_path / "b" / "SYN-A.txt")) == 0
    capsys.readouterr()
    assert run_cli([*args, "--out", str(tmp_path / "c"), "--set", "spatial.nope=1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "unknown field(s) ['nope']" in err and len(err.splitlines()) == 1


@pytest.mark.skipif(not HAS_BOXMOT, reason="boxmot (sctmot[baselines]) not installed")
@pytest.mark.parametrize("name", ["bytetrack", "ocsort", "hybridsort", "botsort", "deepocsort", "rf-bytetrack"])
def test_baseline_adapters_follow_the_tracker_interface(name):
    from sctmot.tracking import TRACKERS, Tracker

    gt = linear_scene([(40, 40), (200, 150)], [(2, 1), (-1, 1.5)], 12, size=16)
    trk = TRACKERS.get(name).from_params((320, 240), {})
    assert isinstance(trk, Tracker) and TRACKERS.get(name).search_space
    outs = [trk.update(d) for d in gt_frames(gt, 12, score=0.9)]
    assert outs[-1].shape == (2, 6) and sorted(outs[-1][:, 4].tolist()) == [1.0, 2.0]
    assert trk.update(np.zeros((0, 5))).shape == (0, 6)


@pytest.mark.parametrize("preset", ["tracker", "tracker-raw", "tracker-kalman"])
def test_tracker_presets_load(preset):
    from sctmot.config import load_config
    from sctmot.tracking import TrackerConfig

    cfg = load_config(TrackerConfig, preset)
    assert cfg.window == 16 and (cfg.predictor == "kalman") == (preset == "tracker-kalman")
    assert (cfg.smoothing == 0.0) == (preset == "tracker-raw")
    if preset == "tracker":
        assert cfg == TrackerConfig()  # the written-out preset is the defaults


def test_track_and_bench_take_learned_weights(dataset, tmp_path, capsys):
    from sctmot.models.smtp import SMTPConfig
    from sctmot.motion.learned import build_model, save_model

    gt_root, det_dir, _ = dataset
    w = tmp_path / "tiny-smtp.safetensors"
    cfg = SMTPConfig(f=16, heads=2, embed_dim=4, d_out=16, decoder_hidden=16)
    save_model(build_model("smtp", cfg), "smtp", w)
    try:
        main(["track", "--seqs", str(gt_root), "--detections", str(det_dir), "--out", str(tmp_path / "r"),
              "--weights", str(w)])  # fmt: skip
    except SystemExit as exc:
        assert exc.code == 0
    assert "predictor smtp" in capsys.readouterr().out and (tmp_path / "r" / "SYN-A.txt").is_file()
    out = tmp_path / "b.json"
    try:
        main(["bench", "backend", "--gt", str(gt_root), "--detections", str(det_dir), "--trackers", "sctmot",
              "--weights", f"smtp={w}", "--json", str(out)])  # fmt: skip
    except SystemExit as exc:
        assert exc.code == 0
    assert json.loads(out.read_text())["rows"][0]["HOTA"] > 90.0
    bad = ["bench", "backend", "--gt", str(gt_root), "--detections", str(det_dir), "--weights", "smtp=nope.st"]
    assert run_cli(bad) == 2 and "nope.st: no such weights file" in capsys.readouterr().err


@pytest.mark.skipif(not HAS_BOXMOT, reason="boxmot (sctmot[baselines]) not installed")
@pytest.mark.parametrize("name", ["botsort-app", "deepocsort-app"])
def test_boxmot_trackers_take_our_embeddings(name):
    from sctmot.tracking import TRACKERS

    gt = linear_scene([(40, 40), (200, 150)], [(2, 1), (-1, 1.5)], 12, size=16)
    cls = TRACKERS.get(name)
    assert cls.uses_embeddings and not TRACKERS.get("botsort").uses_embeddings
    trk = cls.from_params((320, 240), {})
    parts = np.stack([np.eye(8)[:2], np.eye(8)[2:4]])  # (2 detections, 2 parts, 8): one look per UAV
    outs = [trk.update(d, parts) for d in gt_frames(gt, 12, score=0.9)]
    assert outs[-1].shape == (2, 6) and sorted(outs[-1][:, 4].tolist()) == [1.0, 2.0]
    assert trk.update(np.zeros((0, 5)), np.zeros((0, 2, 8))).shape == (0, 6)
