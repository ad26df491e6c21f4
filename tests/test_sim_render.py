"""SynthSwarm rendering: gt boxes match the sprite pixels, visibility drops under occlusion."""

from __future__ import annotations

import numpy as np
import pytest

from _sim_helpers import black_scene
from sctmot.sim.render import render_frame
from sctmot.sim.sprites import ALPHA_VISIBLE, UAV_TYPES, body_axes, make_model, render_sprite


def _overlaps(a, b, margin: int = 0) -> bool:
    m = margin
    apart_x = a[0] + a[2] + m <= b[0] or b[0] + b[2] + m <= a[0]
    return not (apart_x or a[1] + a[3] + m <= b[1] or b[1] + b[3] + m <= a[1])


@pytest.mark.parametrize("seed,index", [(0, 0), (1, 1), (2, 2), (3, 3)])
def test_gt_boxes_are_tight_boxes_of_sprite_pixels(seed: int, index: int) -> None:
    scene = black_scene(seed, index)
    checked = 0
    for f in (0, 6, 12, 18, 24, 29):
        img, anns = render_frame(scene, f, noise=False)
        bg, none = render_frame(scene, f, uavs=False, noise=False)
        assert none == []
        alpha = 1.0 - img.astype(np.float64).min(2) / np.maximum(bg.astype(np.float64).min(2), 1.0)
        for a in anns:
            m = 2  # look a little outside the box too
            if a.vis < 1.0 or any(_overlaps(a.box, b.box, 2 * m) for b in anns if b is not a):
                continue
            x, y, w, h = a.box
            y0, x0 = max(0, y - m), max(0, x - m)
            win = alpha[y0 : y + h + m, x0 : x + w + m] >= ALPHA_VISIBLE - 0.01  # uint8 rounding: < 0.005
            ys, xs = np.nonzero(win)
            assert len(xs), f"no sprite pixels in gt box {a.box}"
            got = (x0 + xs.min(), y0 + ys.min(), x0 + xs.max() + 1, y0 + ys.max() + 1)
            want = (x, y, x + w, y + h)
            assert np.abs(np.subtract(got, want)).max() <= 1, (got, want)
            checked += 1
    assert checked >= 3


def test_pixels_outside_boxes_are_background() -> None:
    scene = black_scene(5, 1)
    img, anns = render_frame(scene, 10, noise=False)
    bg, _ = render_frame(scene, 10, uavs=False, noise=False)
    changed = np.abs(img.astype(int) - bg.astype(int)).max(2) > 12  # well above alpha-fringe levels
    inside = np.zeros_like(changed)
    for a in anns:
        x, y, w, h = a.box
        inside[max(0, y - 1) : y + h + 1, max(0, x - 1) : x + w + 1] = True
    assert changed.any()
    # UAVs below min_visibility are not annotated; everything else that changed must lie in a box
    assert (changed & ~inside).sum() <= 0.02 * changed.sum()


def test_visibility_drops_when_a_nearer_uav_covers_another() -> None:
    scene = black_scene(7, 0, n_uav=(4, 4))
    f = 15
    _, before = render_frame(scene, f, noise=False)
    vis0 = {a.uav: a.vis for a in before}
    target = max(vis0, key=lambda i: scene.px_per_span[f, i])
    other = next(i for i in vis0 if i != target)
    # put `other` right in front of `target`, a bit nearer and larger
    scene.uv[f, other] = scene.uv[f, target] + 0.5
    scene.range[f, other] = scene.range[f, target] * 0.8
    scene.px_per_span[f, other] = scene.px_per_span[f, target] * 1.3
    scene.axes[f, other] = scene.axes[f, target]
    _, after = render_frame(scene, f, noise=False)
    vis1 = {a.uav: a.vis for a in after}
    assert vis0[target] == pytest.approx(1.0)
    assert vis1.get(target, 0.0) < 0.6
    assert vis1[other] == pytest.approx(1.0)


def test_visibility_drops_under_foreground_cloud() -> None:
    scene = black_scene(3, 2)
    _, clear = render_frame(scene, 5, noise=False)
    bg = scene.background
    bg.fg_alpha = np.full(bg.under.shape[:2], 128, np.uint8)  # a uniform half-opaque wisp over everything
    bg.composite = (bg.under * 0.5 + bg.fg_colour * 0.5).astype(np.uint8)
    _, cloudy = render_frame(scene, 5, noise=False)
    v_clear = {a.uav: a.vis for a in clear}
    v_cloud = {a.uav: a.vis for a in cloudy}
    assert v_cloud and set(v_cloud) <= set(v_clear)
    for i, v in v_cloud.items():
        assert v == pytest.approx(v_clear[i] * (1 - 128 / 255), abs=0.02)


@pytest.mark.parametrize("kind", UAV_TYPES)
def test_posture_follows_acceleration(kind: str) -> None:
    """Posture cue: the drawn sprite's mass shifts/tilts with the acceleration direction."""
    model = make_model(kind, np.random.default_rng(0))
    right, down, view = np.array([1.0, 0, 0]), np.array([0, -1.0, 0]), np.array([0, 0, 1.0])

    def tilt(acc_x: float) -> float:
        vel = np.array([0, 0, 6.0]) if kind == "fixedwing" else np.zeros(3)  # fixed-wing seen from behind
        axes = body_axes(kind, vel, np.array([acc_x, 0.0, 0.0]))
        spr = render_sprite(model, axes, right, down, view, 40.0, 0.0)
        ys, xs = np.nonzero(spr.alpha >= ALPHA_VISIBLE)
        return float(np.polyfit(xs - xs.mean(), ys - ys.mean(), 1)[0])  # slope of the silhouette (image y down)

    if kind == "fixedwing":  # banks: a turn to the right (acceleration +x) dips the right wing
        assert tilt(6.0) > tilt(0.0) + 0.05 and tilt(-6.0) < tilt(0.0) - 0.05
    else:  # tilts its thrust axis: accelerating right lowers the right side
        assert tilt(5.0) > 0.05 and tilt(-5.0) < -0.05


def test_identical_look_gives_the_whole_swarm_one_sprite_model() -> None:
    from dataclasses import replace

    from sctmot.sim.presets import load_preset
    from sctmot.sim.scene import make_scene, scene_summary

    cfg = replace(load_preset("synthswarm").scene, mixed_types_prob=1.0)  # would mix airframes if it could
    same = make_scene(replace(cfg, identical_look=True), np.random.default_rng(3), index=1, n_frames=10)
    assert len(same.models) > 1 and all(m is same.models[0] for m in same.models)
    assert len(set(same.types)) == 1 and scene_summary(same)["identical_look"] is True
    mixed = make_scene(cfg, np.random.default_rng(3), index=1, n_frames=10)
    assert scene_summary(mixed)["identical_look"] is False and len({id(m) for m in mixed.models}) == len(mixed.models)
    # the same random draws: the swarm size, the first UAV's type and the sky are the other scene's (the geometry
    # follows the models' spans, so it differs)
    assert same.n_uav == mixed.n_uav and same.types[0] == mixed.types[0]
    assert same.background.style == mixed.background.style
