"""EqMotion baseline: rotation/translation equivariance, agent-permutation equivariance, masking."""

import math

import pytest
import torch

from _motion_helpers import tiny_eqmotion
from sctmot.models.eqmotion import EqMotion


@pytest.fixture(scope="module")
def model() -> EqMotion:
    torch.manual_seed(0)
    m = EqMotion(tiny_eqmotion()).eval().double()
    torch.nn.init.normal_(m.w_out.weight, std=0.5)  # the cv-anchored output layer starts at zero
    return m


def _swarm(n: int = 5, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    start = torch.rand(1, n, 1, 2, generator=g, dtype=torch.float64) * 0.6 + 0.2
    vel = (torch.rand(1, n, 1, 2, generator=g, dtype=torch.float64) - 0.5) * 0.02
    acc = (torch.rand(1, n, 1, 2, generator=g, dtype=torch.float64) - 0.5) * 0.002
    k = torch.arange(8, dtype=torch.float64)[:, None]
    return start + vel * k + acc * k**2


@pytest.mark.parametrize("angle", [0.7, math.pi / 2, 2.5])
def test_rotation_translation_equivariance(model, angle):
    pos = _swarm()
    mask = torch.ones(1, 5, dtype=torch.bool)
    rot = torch.tensor([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]], dtype=torch.float64)
    shift = torch.tensor([0.3, -0.2], dtype=torch.float64)
    with torch.no_grad():
        out = model(pos, mask)
        out_t = model(pos @ rot.T + shift, mask)
    torch.testing.assert_close(out_t, out @ rot.T + shift, atol=1e-9, rtol=1e-9)


def test_output_is_not_trivially_constant(model):
    mask = torch.ones(1, 5, dtype=torch.bool)
    with torch.no_grad():
        a, b = model(_swarm(seed=1), mask), model(_swarm(seed=2), mask)
    assert not torch.allclose(a - _swarm(seed=1)[:, :, -1:], b - _swarm(seed=2)[:, :, -1:])


def test_permutation_equivariance(model):
    pos = _swarm(6, seed=4)
    mask = torch.ones(1, 6, dtype=torch.bool)
    perm = torch.tensor([5, 2, 0, 4, 1, 3])
    with torch.no_grad():
        out, out_p = model(pos, mask), model(pos[:, perm], mask)
    torch.testing.assert_close(out_p, out[:, perm])


def test_padding_and_single_agent(model):
    pos = _swarm(3)
    base = model(pos, torch.ones(1, 3, dtype=torch.bool))
    junk = torch.cat([pos, torch.rand(1, 2, 8, 2, dtype=torch.float64)], 1)
    with torch.no_grad():
        padded = model(junk, torch.tensor([[True, True, True, False, False]]))
        single = model(pos[:, :1], torch.ones(1, 1, dtype=torch.bool))
    torch.testing.assert_close(padded[:, :3], base)
    assert single.shape == (1, 1, 12, 2) and torch.isfinite(single).all()


def test_kalman_anchor_starts_at_the_kalman_forecast_and_stays_equivariant():
    from dataclasses import replace

    from sctmot.motion.geometry import anchor_forecast

    torch.manual_seed(0)
    m = EqMotion(replace(tiny_eqmotion(), anchor="kalman")).eval().double()
    pos, mask = _swarm(), torch.ones(1, 5, dtype=torch.bool)
    with torch.no_grad():
        torch.testing.assert_close(m(pos, mask), anchor_forecast(pos, 12, "kalman"))  # W_out starts at zero
        torch.nn.init.normal_(m.w_out.weight, std=0.5)
        rot = torch.tensor([[0.6, -0.8], [0.8, 0.6]], dtype=torch.float64)
        shift = torch.tensor([0.1, 0.4], dtype=torch.float64)
        torch.testing.assert_close(m(pos @ rot.T + shift, mask), m(pos, mask) @ rot.T + shift, atol=1e-9, rtol=1e-9)
