"""Forecast protocol (windows, context, gaps), ADE/FDE numbers, causality and the forecast CLI."""

import json

import numpy as np
import pytest

from sctmot.eval.forecast import ForecastStats, evaluate_forecast
from sctmot.io import MotTable, SeqInfo, discover_sequences
from sctmot.motion import build_predictor
from sctmot.motion.windows import extract_windows


def _table(rows):
    a = np.array(rows, float)  # frame, id, cx, cy
    return MotTable.from_arrays(
        frame=a[:, 0], ids=a[:, 1], boxes=np.column_stack([a[:, 2:4] - 1, np.full((len(a), 2), 2.0)])
    )


def test_hand_computed_windows_with_gap_and_context():
    # object 1: frames 1..6 (x = frame); object 2: frames 1..3 and 5..6 (gap at 4), y = 10
    rows = [(f, 1, f, 0) for f in range(1, 7)] + [(f, 2, 0, 10 + f) for f in (1, 2, 3, 5, 6)]
    groups = extract_windows(_table(rows), SeqInfo("s", 6, 100, 100), history=2, horizon=2)
    # t must satisfy t-2 >= 1 and t+1 <= 6 -> t in 3..5; object 2 scored only at t=3? needs frames 1..4 -> no.
    assert [g.frame for g in groups] == [3, 4, 5]
    g3 = groups[0]
    assert g3.ids.tolist() == [1, 2]  # object 2 observed at frames 1,2: swarm context
    assert g3.target_mask.tolist() == [True, False]
    np.testing.assert_allclose(g3.positions[0], [[1, 0], [2, 0]])
    np.testing.assert_allclose(g3.target[0], [[3, 0], [4, 0]])
    g4 = groups[1]  # history frames 2,3: object 2 present -> context, future 4,5 has a gap
    assert g4.ids.tolist() == [1, 2] and g4.target_mask.tolist() == [True, False]
    g5 = groups[2]  # history 3,4: object 2 missing at 4 -> not in context
    assert g5.ids.tolist() == [1]


def test_ade_fde_hand_computed():
    # one object, x = 0,1,2 then jumps: 3, 5 -> cv (mean vel 1) predicts 3, 4; errors 0, 1
    rows = [(1, 1, 0, 0), (2, 1, 1, 0), (3, 1, 2, 0), (4, 1, 3, 0), (5, 1, 5, 0)]
    seq_info = SeqInfo("s", 5, 30, 40)

    class Seq:
        name = "s"
        info = seq_info

        def load_gt(self):
            return _table(rows)

    res = evaluate_forecast([Seq()], {"cv": build_predictor("cv", history=3, horizon=2)}, history=3, horizon=2)
    s = res.overall["cv"]
    assert s.windows == 1
    assert s.ade_px == pytest.approx(0.5) and s.fde_px == pytest.approx(1.0)
    assert s.ade_norm == pytest.approx(0.5 / 50) and s.fde_norm == pytest.approx(1.0 / 50)
    assert s.per_step_px == pytest.approx([0.0, 1.0])


def test_own_ade_removes_the_error_the_swarm_shares():
    # two UAVs fly along x; at frame 5 the whole image jumps by 3 px (a camera shake): cv misses both by the
    # same vector, so nothing is left once the shared part is removed; a third UAV alone is left out of it
    rows = [(f, i, f + (3 if f >= 5 else 0), 10 * i) for f in range(1, 7) for i in (1, 2)]
    info = SeqInfo("s", 6, 100, 100)

    class Seq:
        name = "s"

        def __init__(self, rows):
            self.rows, self.info = rows, info

        def load_gt(self):
            return _table(self.rows)

    cv = {"cv": build_predictor("cv", history=3, horizon=2)}
    s = evaluate_forecast([Seq(rows)], cv, history=3, horizon=2).overall["cv"]
    assert s.ade_px == pytest.approx(2.25) and s.ade_own_px == pytest.approx(0.0)  # errors (0, 3), (3, 3)
    assert s.ade_shared_px == pytest.approx(2.25)
    alone = evaluate_forecast([Seq([r for r in rows if r[1] == 1])], cv, history=3, horizon=2).overall["cv"]
    assert alone.ade_px == pytest.approx(2.25) and np.isnan(alone.ade_own_px) and np.isnan(alone.ade_shared_px)
    assert alone.to_json()["ADE_own_px"] is None and alone.to_json()["ADE_px"] == pytest.approx(2.25)  # JSON null


def test_stats_pool_windows():
    s = ForecastStats.from_errors(np.array([[1.0, 2.0], [3.0, 6.0]]), np.zeros((2, 2)))
    assert (s.ade_px, s.fde_px, s.windows) == (3.0, 4.0, 2)


def test_future_frames_cannot_change_a_prediction():
    rng = np.random.default_rng(0)
    rows = [(f, i, 50 + 3 * f + rng.normal(), 40 + i * 20 + f) for f in range(1, 31) for i in (1, 2, 3)]
    info = SeqInfo("s", 30, 400, 300)
    later = [(f, i, x + (100 if f >= 20 else 0), y) for f, i, x, y in rows]  # change every frame >= 20
    g_a = {g.frame: g for g in extract_windows(_table(rows), info, 8, 4)}
    g_b = {g.frame: g for g in extract_windows(_table(later), info, 8, 4)}
    kf = build_predictor("kalman", horizon=4)
    for t in range(9, 21):  # history t-8..t-1 <= 19: unchanged inputs
        pa = kf.predict(g_a[t].positions[None], np.ones((1, 3), bool), (400, 300))
        pb = kf.predict(g_b[t].positions[None], np.ones((1, 3), bool), (400, 300))
        np.testing.assert_array_equal(pa, pb)
    assert not np.allclose(g_a[20].target, g_b[20].target)


def test_uavswarm_val_baselines(uavswarm_root):
    """On the held-out real sequences: mean-velocity cv beats last-velocity cv (annotation steps)."""
    from sctmot.io.splits import select_split

    seqs = select_split(discover_sequences(uavswarm_root), "uavswarm-val")[:2]
    res = evaluate_forecast(seqs, {n: build_predictor(n) for n in ("cv", "cv-last")})
    assert res.overall["cv"].windows > 1000
    assert res.overall["cv"].ade_px < res.overall["cv-last"].ade_px


def test_forecast_cli_json_and_plot(tmp_path):
    from _motion_helpers import write_swarm_root
    from sctmot.cli import main

    root = write_swarm_root(tmp_path / "gt", n_seqs=2, n_frames=40)
    out = tmp_path / "f.json"
    png = tmp_path / "f.png"
    main(["forecast", "--gt", str(root), "--predictors", "cv,cv-last,kalman", "--json", str(out), "--plot", str(png)])
    data = json.loads(out.read_text())
    assert set(data["predictors"]) == {"cv", "cv-last", "kalman"}
    assert data["predictors"]["cv"]["windows"] == 2 * 4 * (40 - 20 + 1)
    assert {"ADE_px", "FDE_px", "ADE_norm", "FDE_norm", "windows"} <= set(data["predictors"]["cv"])
    assert set(data["per_sequence"]) == {"SWARM-00", "SWARM-01"}
    assert png.stat().st_size > 1000


def test_forecast_cli_errors(tmp_path, capsys):
    from _motion_helpers import write_swarm_root
    from sctmot.cli import main

    root = write_swarm_root(tmp_path / "gt", n_seqs=1, n_frames=30)
    for args, msg in (
        (["--predictors", "nope"], "unknown predictor"),
        (["--predictors", "cv", "--weights", f"x={tmp_path / 'missing.safetensors'}"], "no such weights file"),
        (["--predictors", "smtp", "--history", "4"], "needs T=8"),
        (["--predictors", "smtp@4"], "NAME@T needs an analytic predictor"),
        (["--predictors", "cv@1"], "NAME@T needs an analytic predictor"),
        (["--predictors", "cv@x"], "NAME@T needs an analytic predictor"),
        (["--predictors", "foo@8"], "unknown predictor 'foo'"),
        (["--predictors", "cv@12"], "needs T=12 history frames"),
    ):
        with pytest.raises(SystemExit) as e:
            main(["forecast", "--gt", str(root), *args])
        assert e.value.code == 2
        assert msg in capsys.readouterr().err


def test_forecast_cli_analytic_predictor_at_a_shorter_history(tmp_path):
    """``cv@4`` on T = 8 windows is cv fed the last 4 frames: the same windows, its own errors."""
    from dataclasses import replace

    from _motion_helpers import write_swarm_root
    from sctmot.cli import main
    from sctmot.eval.forecast import predict_groups
    from sctmot.motion.windows import extract_windows

    root = write_swarm_root(tmp_path / "gt", n_seqs=1, n_frames=40)
    out = tmp_path / "f.json"
    main(["forecast", "--gt", str(root), "--predictors", "cv,cv@4", "--json", str(out)])
    data = json.loads(out.read_text())["predictors"]
    assert data["cv@4"]["windows"] == data["cv"]["windows"]
    seq = discover_sequences(root)[0]
    groups = [g for g in extract_windows(seq.load_gt(), seq.info, history=8, horizon=12) if g.target_mask.any()]
    short = [replace(g, positions=g.positions[:, -4:], sizes=g.sizes[:, -4:]) for g in groups]
    cv4 = build_predictor("cv", history=4, horizon=12)
    manual = np.concatenate([p[g.target_mask] for p, g in zip(predict_groups(cv4, short, 64), short, strict=True)])
    target = np.concatenate([g.target[g.target_mask] for g in groups])
    assert data["cv@4"]["ADE_px"] == pytest.approx(np.linalg.norm(manual - target, axis=-1).mean(), rel=1e-9)
