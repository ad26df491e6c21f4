"""Constant-velocity and Kalman predictors: formulas, masks, registry."""

import numpy as np
import pytest

from sctmot.motion import PREDICTORS, build_predictor


def _line(n_agents: int = 3, t: int = 8, vx: float = 2.0, vy: float = -1.0) -> np.ndarray:
    k = np.arange(t, dtype=float)
    base = np.stack([10 + vx * k, 50 + vy * k], -1)  # (T, 2)
    return np.stack([base + 5 * i for i in range(n_agents)])[None]  # (1, N, T, 2)


def test_registry_names():
    for name in ("cv", "cv-last", "kalman"):
        assert name in PREDICTORS


def test_cv_mean_velocity_formula():
    pos = np.array([[[[0.0, 0.0], [0.0, 0.0], [3.0, 3.0], [3.0, 6.0]]]])  # T=4
    out = build_predictor("cv", horizon=3).predict(pos, np.ones((1, 1), bool), (100, 100))
    v = (pos[0, 0, -1] - pos[0, 0, 0]) / 3
    np.testing.assert_allclose(out[0, 0], pos[0, 0, -1] + np.arange(1, 4)[:, None] * v)
    last = build_predictor("cv-last", horizon=2).predict(pos, np.ones((1, 1), bool), (100, 100))
    np.testing.assert_allclose(last[0, 0], [[3.0, 9.0], [3.0, 12.0]])


@pytest.mark.parametrize("name", ["cv", "cv-last", "kalman"])
def test_shapes_and_mask(name):
    pos = _line(4)
    mask = np.array([[True, True, False, True]])
    out = build_predictor(name, horizon=5).predict(pos, mask, (640, 480))
    assert out.shape == (1, 4, 5, 2)
    assert np.all(out[0, 2] == 0)


def test_kalman_converges_on_linear_motion_with_sizes():
    pos = _line(2, t=30)
    sizes = np.full(pos.shape, 12.0)
    out = build_predictor("kalman", horizon=4).predict(pos, np.ones((1, 2), bool), (640, 480), sizes=sizes)
    expect = pos[0, :, -1][:, None] + np.arange(1, 5)[None, :, None] * np.array([2.0, -1.0])
    np.testing.assert_allclose(out[0], expect, atol=0.05)


def test_kalman_agents_are_independent():
    pos = _line(3)
    kf = build_predictor("kalman", horizon=3)
    full = kf.predict(pos, np.ones((1, 3), bool), (640, 480))
    one = kf.predict(pos[:, 1:2], np.ones((1, 1), bool), (640, 480))
    np.testing.assert_allclose(full[:, 1:2], one)
