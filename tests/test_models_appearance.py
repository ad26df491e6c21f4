"""The appearance branch: part embeddings of crops, posture attention, L_asso and association top-1."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from sctmot.errors import SctmotError
from sctmot.eval.association import association_top1
from sctmot.models.appearance import (
    APPEARANCES,
    AppearanceConfig,
    association_loss,
    crop_boxes,
    load_appearance,
    posture_attention,
)

SMALL = AppearanceConfig(crop=16, widths=(8, 16), dim=8)


@pytest.fixture(scope="module")
def branch():
    torch.manual_seed(0)
    return APPEARANCES.build("homa", SMALL).eval()


@pytest.fixture(scope="module")
def frame():
    rng = np.random.default_rng(0)
    return rng.integers(0, 255, (96, 128, 3), dtype=np.uint8)


def test_embeddings_are_unit_part_vectors_per_detection(branch, frame):
    boxes = np.array([[10.0, 10, 30, 26], [60, 40, 75, 52], [100, 70, 120, 90]])
    e = branch.embed(frame, boxes)
    assert e.shape == (3, SMALL.parts, SMALL.dim) and e.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(e, axis=-1), 1.0, atol=1e-5)


def test_permuting_the_detections_permutes_their_embeddings(branch, frame):
    boxes = np.array([[10.0, 10, 30, 26], [60, 40, 75, 52], [100, 70, 120, 90], [5, 60, 9, 63]])
    perm = np.array([2, 0, 3, 1])
    np.testing.assert_allclose(branch.embed(frame, boxes)[perm], branch.embed(frame, boxes[perm]), atol=1e-5)


def test_a_single_uav_tiny_boxes_and_boxes_off_the_frame_embed(branch, frame):
    assert branch.embed(frame, np.array([[50.0, 50, 52, 53]])).shape == (1, 4, 8)  # 2 x 3 px: widened to min_box
    out = branch.embed(frame, np.array([[-20.0, -10, 5, 4], [120, 90, 140, 110]]))  # partly outside: border repeats
    assert np.isfinite(out).all()


def test_crops_sample_the_box_pixel_aligned():
    img = np.zeros((40, 40, 3), np.uint8)
    img[10:20, 10:20] = 255
    crop = crop_boxes(img, np.array([[10.0, 10, 20, 20]]), AppearanceConfig(crop=10, context=1.0, min_box=1))
    assert crop.shape == (1, 10, 10, 3) and crop.min() == 255  # the box's pixels exactly, none of the border


def test_posture_attention_ignores_invalid_frames_and_pools_to_zero_without_any():
    torch.manual_seed(0)
    parts = F.normalize(torch.randn(2, 5, 3, 4), dim=-1)
    valid = torch.tensor([[True, True, False, False, True], [False] * 5])
    pooled = posture_attention(parts, valid, 0.1)
    garbage = parts.clone()
    garbage[0, 2:4] = F.normalize(torch.randn(2, 3, 4), dim=-1)
    torch.testing.assert_close(posture_attention(garbage, valid, 0.1)[0], pooled[0])
    assert pooled[1].abs().max() == 0


def _toy_clip(t: int = 5, n: int = 4, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    identity = F.normalize(torch.randn(1, n, 3, 8, generator=g), dim=-1)
    noisy = identity + 0.2 * torch.randn(t, n, 3, 8, generator=g)
    return F.normalize(noisy, dim=-1), torch.ones(t, n, dtype=torch.bool)


def test_l_asso_is_lower_for_the_true_assignment_than_for_shuffled_identities():
    parts, present = _toy_clip()
    own, terms = association_loss(parts, present, AppearanceConfig())
    shuffled = torch.stack([parts[i, torch.roll(torch.arange(4), i)] for i in range(5)])
    assert terms == 4 * 4 * 3  # frames 2..5 x 4 tracklets x 3 parts
    assert own < association_loss(shuffled, present, AppearanceConfig())[0]


def test_l_asso_masks_absent_detections_and_a_single_uav_costs_nothing():
    parts, present = _toy_clip()
    present[2, 1] = False
    loss, terms = association_loss(parts, present, AppearanceConfig())
    garbage = parts.clone()
    garbage[2, 1] = F.normalize(torch.randn(3, 8), dim=-1)
    assert torch.isclose(association_loss(garbage, present, AppearanceConfig())[0], loss)
    assert terms == (4 * 4 - 1) * 3
    one, n1 = association_loss(parts[:, :1], present[:, :1], AppearanceConfig())
    assert n1 == 4 * 3 and abs(float(one)) < 1e-6  # one candidate: P_A = 1


def test_top1_counts_hits_by_size_bin_and_swarm_kind():
    parts, present = _toy_clip()
    sizes = np.tile([5.0, 10.0, 20.0, 40.0], (5, 1))
    out = association_top1(parts, present, sizes, AppearanceConfig(), mixed=False)
    assert out["all"] == (16, 16) and out["<8px"] == (4, 4) and out[">=32px"] == (4, 4)
    assert out["homogeneous"] == (16, 16) and "mixed" not in out
    shuffled = torch.stack([parts[i, torch.roll(torch.arange(4), i)] for i in range(5)])
    assert association_top1(shuffled, present, sizes, AppearanceConfig())["all"][0] < 8


def test_weights_round_trip(tmp_path, branch, frame):
    from sctmot.config import to_dict
    from sctmot.io.weights import save_weights

    path = tmp_path / "app.safetensors"
    save_weights(path, branch.state_dict(), "appearance", to_dict(branch.config), {"command": "test"})
    boxes = np.array([[10.0, 10, 30, 26]])
    np.testing.assert_array_equal(load_appearance(path, fuse=False).embed(frame, boxes), branch.embed(frame, boxes))
    fused = load_appearance(path)  # batch norms folded: the same embeddings to float precision
    np.testing.assert_allclose(fused.embed(frame, boxes), branch.embed(frame, boxes), atol=1e-5)
    with pytest.raises(SctmotError, match="expected appearance"):
        load_appearance("smtp")
