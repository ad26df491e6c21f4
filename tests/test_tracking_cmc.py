"""Camera-motion compensation: known shifts and rotations recovered within a pixel; the tracker follows a pan."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from sctmot.errors import SctmotError
from sctmot.tracking import SCTTracker, TrackerConfig
from sctmot.tracking.cmc import CameraMotion, CMCConfig, apply_affine
from sctmot.tracking.tracklet import TrackletBank


def _texture(w: int = 320, h: int = 240, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = cv2.GaussianBlur((rng.random((h, w)) * 255).astype(np.uint8), (0, 0), 6.0)  # sky-like, low frequency
    img = cv2.normalize(img, None, 0, 255, cv2.NORM_MINMAX)
    return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)


@pytest.mark.parametrize("method", ["sparse", "ecc"])
@pytest.mark.parametrize(
    "angle, scale, shift", [(0.0, 1.0, (5.0, -3.0)), (1.5, 1.0, (2.0, 1.0)), (-1.0, 1.03, (-4.0, 2.5))]
)
def test_a_known_camera_motion_is_recovered_within_a_pixel(method, angle, scale, shift):
    img = _texture()
    a = cv2.getRotationMatrix2D((160.0, 120.0), angle, scale)
    a[:, 2] += shift
    moved = cv2.warpAffine(img, a, (320, 240), borderMode=cv2.BORDER_REFLECT)
    cmc = CameraMotion(CMCConfig(method))
    assert np.allclose(cmc.estimate(img), np.eye(2, 3))  # the first frame: identity
    est = cmc.estimate(moved)
    corners = np.array([[0.0, 0.0], [320, 0], [0, 240], [320, 240]])
    assert np.abs(apply_affine(est, corners) - apply_affine(a, corners)).max() < 1.0 and cmc.failures == 0


def test_a_textureless_frame_is_the_identity_and_counted():
    cmc = CameraMotion(CMCConfig("sparse"))
    flat = np.full((120, 160, 3), 128, np.uint8)
    cmc.estimate(flat)
    assert np.allclose(cmc.estimate(flat), np.eye(2, 3)) and cmc.failures == 1


def _noisy_sky(rng: np.random.Generator) -> np.ndarray:
    """A hazy, textureless sky: a faint vertical gradient under fresh sensor noise (what the corners lie on)."""
    sky = np.linspace(165, 185, 384)[:, None].repeat(640, 1) + rng.normal(0, 3, (384, 640))
    return cv2.cvtColor(sky.clip(0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)


def test_an_estimate_fitted_to_sensor_noise_is_rejected_as_explaining_nothing():
    rng = np.random.default_rng(3)
    frames = [_noisy_sky(rng) for _ in range(21)]
    grid = np.stack(np.meshgrid(np.linspace(0, 640, 9), np.linspace(0, 384, 5)), -1).reshape(-1, 2)
    loose, checked = CameraMotion(CMCConfig("sparse", verify=False)), CameraMotion(CMCConfig("sparse"))
    err = {"loose": [], "checked": []}  # the camera is still: any motion an estimate reports is its error
    for f in frames:
        for name, cmc in (("loose", loose), ("checked", checked)):
            err[name].append(np.linalg.norm(apply_affine(cmc.estimate(f), grid) - grid, axis=1).mean())
    assert loose.failures == 0 and np.mean(err["loose"]) > 0.8  # the fit on noise gives motion: the case to guard
    assert checked.rejected >= 15 and np.mean(err["checked"]) < 0.2


def test_verify_keeps_a_true_motion_on_a_textured_frame():
    img = _texture()
    moved = cv2.warpAffine(img, np.float32([[1, 0, 3.0], [0, 1, 2.0]]), (320, 240), borderMode=cv2.BORDER_REFLECT)
    cmc = CameraMotion(CMCConfig("sparse", verify=True))
    cmc.estimate(img)
    assert np.abs(cmc.estimate(moved)[:, 2] - [3.0, 2.0]).max() < 0.5 and cmc.rejected == 0


@pytest.mark.parametrize("pan", [True, False])
def test_a_rejected_estimate_keeps_the_pan_going_or_is_the_identity_when_the_camera_stopped(pan, monkeypatch):
    img = _texture()
    step = np.float32([[1, 0, 4.0], [0, 1, 0.0]])
    frames = [img, cv2.warpAffine(img, step, (320, 240), borderMode=cv2.BORDER_REFLECT)]
    third = cv2.warpAffine(frames[1], step, (320, 240), borderMode=cv2.BORDER_REFLECT) if pan else frames[1]
    cmc = CameraMotion(CMCConfig("sparse"))
    cmc.estimate(frames[0])
    assert np.abs(cmc.estimate(frames[1])[:, 2] - [4.0, 0.0]).max() < 0.5  # the pan, measured
    bogus = np.array([[1.0, 0.0, -2.0], [0.0, 1.0, 2.0]])  # (downscaled px) what a fit on noise might give
    monkeypatch.setattr(cmc, "_sparse", lambda *_: bogus.copy())
    a = cmc.estimate(third)
    assert cmc.rejected == 1
    assert np.abs(a[:, 2] - ([4.0, 0.0] if pan else [0.0, 0.0])).max() < 0.5


def test_unknown_method_is_an_error():
    with pytest.raises(SctmotError, match="cmc method"):
        CMCConfig("optical")


def test_bank_warp_moves_centres_boxes_and_forecasts_and_scales_sizes():
    bank = TrackletBank(window=4, horizon=2)
    bank.add(np.array([[10.0, 20.0, 30.0, 40.0]]), np.array([0.9]), frame=1, confirmed=True)
    a = np.array([[2.0, 0.0, 1.0], [0.0, 2.0, -1.0]])  # zoom x2 and a shift
    bank.warp(a)
    assert bank.centers[0, -1].tolist() == [41.0, 59.0] and bank.sizes[0, -1].tolist() == [40.0, 40.0]
    assert bank.out_box[0].tolist() == [21.0, 39.0, 61.0, 79.0]


def test_with_compensation_a_hovering_uav_under_a_panning_camera_keeps_one_id():
    """The UAV stands still in the world; the camera pans 6 px/frame then stops. Without CMC the tracker
    extrapolates the pan after it stopped; with it, it knows the UAV hovers."""
    shift = [6.0] * 8 + [0.0] * 6
    x, frames = 100.0, []
    for dx in shift:
        x -= dx  # image position moves against the pan
        frames.append(np.array([[x, 50.0, x + 8.0, 58.0, 0.9]]))
    outs = {}
    for use in (False, True):
        trk = SCTTracker(TrackerConfig(predictor="cv", smoothing=0.0, min_hits=1), (320, 240))
        preds = []
        for dx, d in zip(shift, frames, strict=True):
            if use:
                trk.apply_camera_motion(np.array([[1.0, 0.0, -dx], [0.0, 1.0, 0.0]]))
            if trk.bank is not None:
                preds.append(trk.predict()[1][0, 0])
            trk.update(d)
        outs[use] = preds
    truth = [f[0, 0] + 4.0 for f in frames[1:]]
    err = {k: np.abs(np.array(v) - truth)[8:].max() for k, v in outs.items()}  # after the camera stopped
    assert err[True] < 0.5 < err[False]


def test_a_degenerate_estimate_is_a_failure_not_a_warp_the_tracker_refuses(monkeypatch):
    """The tracker now refuses a NaN or singular camera motion (audit 5, SA1): an estimate that comes out so must
    fall back to the identity, counted as a failure, rather than stop the video."""
    import numpy as np

    from sctmot.tracking.cmc import CameraMotion, CMCConfig

    cmc = CameraMotion(CMCConfig("sparse", verify=False))
    monkeypatch.setattr(cmc, "_sparse", lambda *a: np.array([[np.nan, 0, 0], [0, 1, 0]]))
    frame = np.full((64, 96, 3), 100, np.uint8)
    cmc.estimate(frame)
    np.testing.assert_array_equal(cmc.estimate(frame), np.eye(2, 3))
    monkeypatch.setattr(cmc, "_sparse", lambda *a: np.zeros((2, 3)))
    np.testing.assert_array_equal(cmc.estimate(frame), np.eye(2, 3))
    assert cmc.failures == 2
