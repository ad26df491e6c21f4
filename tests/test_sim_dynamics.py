"""SynthSwarm dynamics: formation slots are held, neighbours are coupled, sub-swarms split and merge."""

from __future__ import annotations

import numpy as np
import pytest

from sctmot.sim.camera import CameraConfig, make_camera
from sctmot.sim.dynamics import FORMATIONS, DynamicsConfig, Perturbation, formation_offsets, simulate_swarm

SPACING = 4.0


def _steady(**kw) -> DynamicsConfig:
    return DynamicsConfig(n_frames=kw.pop("n_frames", 300), split_prob=0.0, merge_prob=0.0, groups=(1, 1), **kw)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_formation_slots_held_after_transitions_settle(seed: int) -> None:
    traj = simulate_swarm(_steady(), np.random.default_rng(seed), n_uav=8, range_m=60.0, spacing=SPACING)
    err = np.linalg.norm(traj.pos - traj.slot, axis=2)  # (F, N) metres
    settled = traj.settled & ~traj.is_leader
    assert settled.sum() > 100
    assert np.percentile(err[settled], 95) < 0.25 * SPACING
    assert err[settled].max() < 0.6 * SPACING


@pytest.mark.parametrize("name", FORMATIONS)
def test_formation_offsets_are_separated(name: str) -> None:
    off = formation_offsets(name, 9, SPACING, np.random.default_rng(0))
    d = np.linalg.norm(off[:, None] - off[None], axis=2) + np.eye(9) * 1e9
    assert off.shape == (9, 3) and np.allclose(off[0], 0)
    assert d.min() > 0.6 * SPACING


def test_settled_formation_matches_its_offsets() -> None:
    """In a settled column the followers trail the leader along its heading."""
    cfg = _steady(formations=("column",), transition_every=(100.0, 100.0))
    traj = simulate_swarm(cfg, np.random.default_rng(3), n_uav=5, range_m=60.0, spacing=SPACING)
    f = traj.n_frames - 1
    lead = int(np.flatnonzero(traj.is_leader[f])[0])
    v = traj.vel[f, lead] * np.array([1, 0, 1])
    heading = v / np.linalg.norm(v)
    along = (traj.pos[f] - traj.pos[f, lead]) @ heading
    others = np.sort(along[np.arange(5) != lead])
    assert np.all(others < 0)  # everyone behind the leader
    assert np.allclose(np.diff(others), SPACING, atol=0.3 * SPACING)


def test_perturbing_one_uav_changes_its_neighbours_later_not_before() -> None:
    cfg = _steady(n_frames=90)
    base = simulate_swarm(cfg, np.random.default_rng(4), n_uav=8, range_m=60.0, spacing=SPACING)
    follower = int(np.flatnonzero(~base.is_leader[40])[0])
    push = Perturbation(uav=follower, frame=40, frames=6, accel=(0.0, 8.0, 0.0))
    pushed = simulate_swarm(cfg, np.random.default_rng(4), perturb=push, n_uav=8, range_m=60.0, spacing=SPACING)
    dev = np.linalg.norm(pushed.pos - base.pos, axis=2)  # (F, N)
    assert dev[:40].max() == 0.0  # nothing changes before the push
    assert dev[50, follower] > 0.1
    # its nearest neighbour reacts (separation/alignment) within the following frames
    d = np.linalg.norm(base.pos[40] - base.pos[40, follower], axis=1)
    d[follower] = np.inf
    nearest = int(np.argmin(d))
    assert dev[40:60, nearest].max() > 0.01
    assert (dev[60] > 0.01).sum() >= 2


def test_leader_manoeuvre_reaches_rear_slots_later() -> None:
    """Chain reaction: a push on the leader shows up first in near slots, then in far ones."""
    cfg = _steady(n_frames=120, formations=("column",), transition_every=(100.0, 100.0), tau_rank=0.25)
    base = simulate_swarm(cfg, np.random.default_rng(5), n_uav=6, range_m=60.0, spacing=SPACING)
    lead = int(np.flatnonzero(base.is_leader[60])[0])
    push = Perturbation(uav=lead, frame=60, frames=8, accel=(0.0, 10.0, 0.0))
    pushed = simulate_swarm(cfg, np.random.default_rng(5), perturb=push, n_uav=6, range_m=60.0, spacing=SPACING)
    dev = np.abs(pushed.pos[..., 1] - base.pos[..., 1])  # vertical deviation (F, N)
    rank = np.linalg.norm(base.pos[60] - base.pos[60, lead], axis=1)
    order = np.argsort(rank)
    first = [int(np.argmax(dev[60:, i] > 0.3)) for i in order[1:]]  # frames until each follower has moved 30 cm
    assert first[0] < first[-1]
    assert all(f > 0 for f in first)


def test_split_and_merge_change_groups() -> None:
    cfg = DynamicsConfig(n_frames=300, split_prob=1.0, merge_prob=1.0, groups=(1, 1))
    traj = simulate_swarm(cfg, np.random.default_rng(6), n_uav=12, range_m=60.0)
    n_groups = np.array([len(np.unique(g)) for g in traj.group])
    assert n_groups[0] == 1 and n_groups.max() == 2 and n_groups[-1] == 1
    assert traj.is_leader.sum(1).max() == 2


def test_camera_modes_move_the_image() -> None:
    cfg = _steady(n_frames=120)
    traj = simulate_swarm(cfg, np.random.default_rng(7), n_uav=5, range_m=60.0)
    centroid = traj.pos.mean(1)
    still = make_camera(CameraConfig(shake=(0, 0)), np.random.default_rng(0), 640, 384, centroid, 30.0, "static")
    pan = make_camera(CameraConfig(shake=(0, 0)), np.random.default_rng(0), 640, 384, centroid, 30.0, "pan")
    zoom = make_camera(CameraConfig(shake=(0, 0)), np.random.default_rng(0), 640, 384, centroid, 30.0, "zoom")
    assert np.ptp(still.yaw) == 0 and np.ptp(pan.yaw) > 0.01
    assert zoom.zoom[-1] > 1.1 and still.zoom.max() == 1.0
    uv_s, _ = still.project(traj.pos)
    uv_p, _ = pan.project(traj.pos)
    assert np.abs(uv_s - uv_p).max() > 5


def test_background_warp_matches_the_projection_of_directions() -> None:
    """Clouds (background canvas) and UAVs (projected directions) move together under pan/tilt/zoom/roll."""
    cfg = _steady(n_frames=60)
    traj = simulate_swarm(cfg, np.random.default_rng(8), n_uav=4, range_m=60.0)
    cam = make_camera(
        CameraConfig(shake=(0.002, 0.003)), np.random.default_rng(1), 640, 384, traj.pos.mean(1), 30.0, "zoom"
    )
    az = np.array([-0.2, 0.0, 0.15])
    el = np.array([0.05, 0.2, 0.3])
    cx, cy = 700.0, 400.0  # canvas pixel of az = el = 0
    canvas_xy = np.stack([cx + cam.f0 * az, cy - cam.f0 * el, np.ones(3)], axis=0)  # (3, K) homogeneous
    for f in (0, 30, 59):
        via_canvas = (cam.background_affine(f, cx, cy) @ canvas_xy).T  # (K, 2)
        direct = cam.angles_to_pixels(np.tile(az, (cam.n_frames, 1)), np.tile(el, (cam.n_frames, 1)))[f]
        assert np.allclose(via_canvas, direct, atol=1e-6)
