"""Perturbed-gt detections: determinism, preset statistics against their exact expectations, CLI."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from _eval_helpers import linear_tracks
from sctmot.cli import main
from sctmot.detections import PERTURB_PRESETS, PerturbConfig, expected_stats, perturb_detections, perturb_with_sources
from sctmot.errors import SctmotError
from sctmot.io import MotTable, SeqInfo, discover_sequences, read_det

INFO = SeqInfo("SYN-01", 400, 1280, 720)


def _gt() -> MotTable:
    """20 tracks x 400 frames; half the tracks tiny (10 px), half 30 px."""
    big = linear_tracks(10, 400, size=30.0, spacing=64.0)
    tiny = linear_tracks(10, 400, size=10.0, spacing=64.0)
    tiny.ids += 100
    tiny.boxes[:, 1] += 20
    tiny.boxes[:, 0] += 300
    return MotTable.concat([big, tiny])


def _measured(gt: MotTable, det: MotTable, source: np.ndarray) -> dict[str, float]:
    true = source >= 0
    return {
        "miss_rate": 1 - true.sum() / len(gt),
        "false_positives": float((~true).sum()),
        "low_score_share": float((det.score[true] < 0.5).mean()),
    }


def test_same_seed_same_detections_other_seed_differs() -> None:
    gt = _gt()
    a = perturb_detections(gt, INFO, "medium", seed=7)
    b = perturb_detections(gt, INFO, "medium", seed=7)
    c = perturb_detections(gt, INFO, "medium", seed=8)
    assert np.array_equal(a.frame, b.frame) and np.array_equal(a.boxes, b.boxes) and np.array_equal(a.score, b.score)
    assert len(a) != len(c) or not np.allclose(a.boxes, c.boxes)
    other_name = SeqInfo("SYN-02", INFO.seq_length, INFO.im_width, INFO.im_height)
    d = perturb_detections(gt, other_name, "medium", seed=7)  # the sequence name is part of the seed
    assert len(a) != len(d) or not np.allclose(a.boxes, d.boxes)


def test_detection_rows_are_valid_det_rows() -> None:
    det, source = perturb_with_sources(_gt(), INFO, "hard", seed=0)
    assert (det.ids == -1).all() and (det.cls == -1).all()
    assert (det.boxes[:, 2:] > 0).all()
    assert (np.diff(det.frame) >= 0).all()
    assert det.frame.min() >= 1 and det.frame.max() <= INFO.seq_length
    assert ((det.score > 0) & (det.score <= 1)).all()
    assert len(source) == len(det)


@pytest.mark.parametrize("preset", list(PERTURB_PRESETS))
def test_statistics_match_preset(preset: str) -> None:
    gt = _gt()
    cfg = PERTURB_PRESETS[preset]
    exp = expected_stats(gt, INFO, preset)
    got = _measured(gt, *perturb_with_sources(gt, INFO, preset, seed=11))
    n = len(gt)
    # binomial-ish tolerance, widened for bursts (misses are correlated within a burst)
    mean_burst = sum(cfg.burst_len) / 2
    sd_miss = np.sqrt(exp["miss_rate"] * (1 - exp["miss_rate"]) * mean_burst / n)
    assert abs(got["miss_rate"] - exp["miss_rate"]) < 4 * sd_miss + 0.003, (got, exp)
    assert abs(got["false_positives"] - exp["false_positives"]) < 4 * np.sqrt(exp["false_positives"]) + 1
    n_true = n * (1 - got["miss_rate"])
    sd_low = np.sqrt(cfg.low_score_share * (1 - cfg.low_score_share) / n_true)
    assert abs(got["low_score_share"] - exp["low_score_share"]) < 4 * sd_low


def test_presets_get_harder() -> None:
    gt = _gt()
    stats = [expected_stats(gt, INFO, p) for p in ("easy", "medium", "hard")]
    assert stats[0]["miss_rate"] < stats[1]["miss_rate"] < stats[2]["miss_rate"]
    assert stats[0]["false_positives"] < stats[1]["false_positives"] < stats[2]["false_positives"]
    jitters = [PERTURB_PRESETS[p].center_jitter for p in ("easy", "medium", "hard")]
    assert jitters == sorted(jitters) and len(set(jitters)) == 3


def test_tiny_boxes_are_missed_more() -> None:
    gt = _gt()
    cfg = PerturbConfig(burst_start=0.0, miss_rate=0.05, tiny_miss_rate=0.3, fp_near_rate=0, fp_far_per_frame=0)
    _, source = perturb_with_sources(gt, INFO, cfg, seed=3)
    found = np.zeros(len(gt), bool)
    found[source] = True
    tiny = gt.boxes[:, 2] < cfg.tiny_px
    for mask, p in ((~tiny, 0.05), (tiny, 1 - 0.95 * 0.7)):
        assert 1 - found[mask].mean() == pytest.approx(p, abs=4 * np.sqrt(p * (1 - p) / mask.sum()))


def test_jitter_is_proportional_to_box_size() -> None:
    gt = _gt()
    cfg = PerturbConfig(
        center_jitter=0.1,
        size_jitter=0.05,
        miss_rate=0,
        burst_start=0,
        tiny_miss_rate=0,
        fp_near_rate=0,
        fp_far_per_frame=0,
    )
    det, source = perturb_with_sources(gt, INFO, cfg, seed=5)
    assert len(det) == len(gt) and (source >= 0).all()
    g = gt.select(source)
    rel = (det.centers - g.centers) / g.boxes[:, 2:]  # (K, 2) offsets in box units
    assert rel.std(axis=0) == pytest.approx([0.1, 0.1], rel=0.05)
    assert np.log(det.boxes[:, 2:] / g.boxes[:, 2:]).std(axis=0) == pytest.approx([0.05, 0.05], rel=0.05)
    small = g.boxes[:, 2] < 20
    assert np.abs(det.centers - g.centers)[small].mean() < np.abs(det.centers - g.centers)[~small].mean() / 2


def test_bursts_hide_consecutive_observations() -> None:
    gt = linear_tracks(1, 2000)
    cfg = PerturbConfig(
        miss_rate=0, tiny_miss_rate=0, burst_start=0.01, burst_len=(6, 6), fp_near_rate=0, fp_far_per_frame=0
    )
    _, source = perturb_with_sources(gt, SeqInfo("B", 2000, 640, 480), cfg, seed=1)
    found = np.zeros(len(gt), bool)
    found[source] = True
    edges = np.flatnonzero(np.diff(found.astype(int)))  # run boundaries
    runs = np.diff(np.r_[-1, edges, len(found) - 1])
    values = np.r_[found[0], found[edges + 1]]
    miss_runs = runs[~values]
    assert len(miss_runs) > 5 and miss_runs.min() >= 6  # overlapping bursts merge into longer runs


def test_false_positives_near_targets_do_not_overlap_them() -> None:
    gt = linear_tracks(1, 2000, size=30.0)  # one target: every FP is near it
    gt.boxes[:, 0] = 600.0
    cfg = PerturbConfig(fp_near_rate=0.2, fp_far_per_frame=0.0)
    det, source = perturb_with_sources(gt, SeqInfo("N", 2000, 1280, 720), cfg, seed=2)
    fp = det.select(source < 0)
    assert abs(len(fp) - 0.2 * len(gt)) < 4 * np.sqrt(0.2 * len(gt))
    target = gt.select(fp.frame - 1)  # the gt row of each FP's frame
    lt = np.maximum(fp.xyxy[:, :2], target.xyxy[:, :2])
    rb = np.minimum(fp.xyxy[:, 2:], target.xyxy[:, 2:])
    inter = np.prod(np.clip(rb - lt, 0, None), axis=1)
    assert (inter / fp.boxes[:, 2:].prod(1) < 0.2).all()
    dist = np.linalg.norm(fp.centers - target.centers, axis=1) / 30.0  # in box sizes
    assert dist.min() >= 1.5 - 1e-9 and dist.max() <= 4.0 + 1e-9


def test_far_false_positives_lie_inside_the_image() -> None:
    cfg = PerturbConfig(fp_near_rate=0.0, fp_far_per_frame=2.0)
    det, source = perturb_with_sources(_gt(), INFO, cfg, seed=4)
    xyxy = det.select(source < 0).xyxy
    assert abs(len(xyxy) - 2.0 * INFO.seq_length) < 4 * np.sqrt(2.0 * INFO.seq_length)
    assert (xyxy[:, :2] >= 0).all() and (xyxy[:, 2] <= INFO.im_width).all() and (xyxy[:, 3] <= INFO.im_height).all()


def test_zero_conf_gt_rows_are_not_detected() -> None:
    gt = linear_tracks(2, 50)
    gt.score[gt.ids == 2] = 0
    cfg = PerturbConfig(miss_rate=0, burst_start=0, tiny_miss_rate=0, fp_near_rate=0, fp_far_per_frame=0)
    det, source = perturb_with_sources(gt, SeqInfo("Z", 50, 320, 240), cfg, seed=0)
    assert len(det) == 50 and (gt.ids[source] == 1).all()


def test_bad_presets_and_seeds_are_user_errors(tmp_path: Path) -> None:
    with pytest.raises(SctmotError, match="unknown perturb preset 'brutal'"):
        perturb_detections(_gt(), INFO, "brutal", seed=0)
    with pytest.raises(SctmotError, match="seed must be >= 0"):
        perturb_detections(_gt(), INFO, "easy", seed=-1)
    with pytest.raises(SctmotError, match=r"miss_rate = 1.5 is out of range \[0, 1\]"):
        PerturbConfig(miss_rate=1.5)
    for bad in ({"center_jitter": float("nan")}, {"fp_far_per_frame": float("inf")}, {"high_score_range": (0.6, 2.0)}):
        with pytest.raises(SctmotError, match=f"{next(iter(bad))} = .* is out of range"):
            PerturbConfig(**bad)
    with pytest.raises(SctmotError, match=r"burst_len = \[3\] must be \[low, high\]"):
        PerturbConfig(burst_len=(3,))
    (tmp_path / "p.yaml").write_text("miss_rate: 0.5\nburst_len: [1, 2]\n")
    det = perturb_detections(_gt(), INFO, tmp_path / "p.yaml", seed=0)
    assert len(det) < 0.6 * len(_gt())


def test_cli_perturb_writes_readable_det_files(write_mot_seq, tmp_path: Path, capsys) -> None:
    write_mot_seq(linear_tracks(3, 30), name="A", seq_length=30)
    write_mot_seq(linear_tracks(2, 20), name="B", seq_length=20)
    out = tmp_path / "det"
    main(["perturb", "--gt", str(tmp_path / "gt"), "--out", str(out), "--seed", "3", "--preset", "easy"])
    assert "wrote 2 detection files" in capsys.readouterr().out
    for seq in discover_sequences(tmp_path / "gt"):
        det = read_det(out / f"{seq.name}.txt", seq.info)
        again = perturb_detections(seq.load_gt(), seq.info, "easy", seed=3)
        assert len(det) == len(again) and np.allclose(det.boxes, again.boxes, atol=0.006)
        assert (out / f"{seq.name}.txt").read_text().splitlines()[0].split(",")[-3:] == ["-1", "-1", "-1"]


def test_cli_perturb_unknown_preset_is_one_line_error(write_mot_seq, tmp_path: Path, capsys) -> None:
    write_mot_seq(linear_tracks(1, 3))
    with pytest.raises(SystemExit) as done:
        main(["perturb", "--gt", str(tmp_path / "gt"), "--out", str(tmp_path / "d"), "--seed", "0", "--preset", "x"])
    assert done.value.code == 2
    assert capsys.readouterr().err.strip().startswith("error: unknown perturb preset 'x'")


def test_cli_perturb_bad_gt_is_one_line_error_and_writes_nothing(write_mot_seq, tmp_path: Path, capsys) -> None:
    write_mot_seq(linear_tracks(1, 3), name="A")
    write_mot_seq(name="B", seq_length=3, gt_text="1,1,0,0,5,5,1,1,1\n2,1,0,0,5,0,1,1,1\n")
    with pytest.raises(SystemExit) as done:
        main(["perturb", "--gt", str(tmp_path / "gt"), "--out", str(tmp_path / "d"), "--seed", "0"])
    assert done.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err == f"error: {tmp_path / 'gt' / 'B' / 'gt' / 'gt.txt'}:2: box width and height must be > 0, got w=5 h=0"
    assert not (tmp_path / "d").exists()


def test_uavswarm_statistics_match_presets(uavswarm_root: Path) -> None:
    data = [(s.load_gt(), s.info) for s in discover_sequences(uavswarm_root)]
    n = sum(len(g) for g, _ in data)
    for preset in PERTURB_PRESETS:
        exp = [expected_stats(g, i, preset) for g, i in data]
        runs = [perturb_with_sources(g, i, preset, seed=0) for g, i in data]
        missed = sum(len(g) - (s >= 0).sum() for (g, _), (_, s) in zip(data, runs, strict=True))
        exp_missed = sum(e["miss_rate"] * len(g) for e, (g, _) in zip(exp, data, strict=True))
        fps = sum((s < 0).sum() for _, s in runs)
        exp_fps = sum(e["false_positives"] for e in exp)
        assert abs(missed - exp_missed) / n < 0.015, preset
        assert abs(fps - exp_fps) < 4 * np.sqrt(exp_fps) + 1, preset
