"""Units of the tracker: Hungarian gate, M_S/M_A/M_F, tracklet bank bookkeeping."""

from __future__ import annotations

import numpy as np
import pytest

from sctmot.tracking.association import assign
from sctmot.tracking.similarity import SpatialParams, appearance_similarity, fuse, spatial_similarity
from sctmot.tracking.tracklet import TrackletBank


def test_assign_prefers_one_good_pair_over_two_poor_ones():
    sim = np.array([[0.9, 0.3], [0.3, 0.0]])
    m, ut, ud = assign(sim, 0.2)
    assert m.tolist() == [[0, 0]] and ut.tolist() == [1] and ud.tolist() == [1]


def test_assign_gate_and_empty_inputs():
    m, ut, ud = assign(np.array([[0.05, 0.5]]), 0.1)
    assert m.tolist() == [[0, 1]] and ud.tolist() == [0]
    m, ut, ud = assign(np.zeros((3, 0)), 0.1)
    assert m.shape == (0, 2) and ut.tolist() == [0, 1, 2] and ud.tolist() == []
    m, ut, ud = assign(np.zeros((2, 2)), 0.1)  # everything gated out
    assert m.shape == (0, 2) and ut.tolist() == [0, 1]


def test_spatial_similarity_gaussian_gate_and_recency():
    params = SpatialParams(sigma=1.0, gate=2.0, recency=0.5, lost_growth=0.0, min_size=1.0)
    pred = np.array([[[10.0, 0.0], [14.0, 0.0]]])  # (K=1, A=2, 2): newest says 10, older says 14
    valid = np.ones((1, 2), bool)
    det = np.array([[10.0, 0.0], [30.0, 0.0]])
    ms = spatial_similarity(pred, valid, det, np.array([4.0]), np.zeros(1), params)
    # det 0: distances 0 and 1 size -> (1 * 1 + 0.5 * exp(-0.5)) / 1.5; det 1 is beyond the gate
    assert ms[0, 0] == pytest.approx((1 + 0.5 * np.exp(-0.5)) / 1.5)
    assert ms[0, 1] == 0.0
    only_new = spatial_similarity(pred, np.array([[True, False]]), det, np.array([4.0]), np.zeros(1), params)
    assert only_new[0, 0] == pytest.approx(1.0)


def test_spatial_similarity_widens_for_lost_tracklets():
    params = SpatialParams(sigma=1.0, gate=3.0, lost_growth=0.5)
    pred, valid, det = np.array([[[0.0, 0.0]]]), np.ones((1, 1), bool), np.array([[40.0, 0.0]])
    seen = spatial_similarity(pred, valid, det, np.array([10.0]), np.zeros(1), params)
    lost = spatial_similarity(pred, valid, det, np.array([10.0]), np.array([4.0]), params)
    assert seen[0, 0] == 0.0  # 4 sizes away: gated
    assert lost[0, 0] == pytest.approx(np.exp(-0.5 * (4 / 3) ** 2))  # sigma 1 * (1 + 0.5 * 4) = 3


def test_appearance_similarity_and_fusion():
    det = np.array([[[1.0, 0.0]], [[0.0, 1.0]]])  # (N=2, parts=1, d=2)
    bank = np.zeros((1, 3, 1, 2))
    bank[0, 1:, 0] = [1.0, 0.0]
    valid = np.array([[False, True, True]])
    ma = appearance_similarity(det, bank, valid)
    np.testing.assert_allclose(ma, [[1.0, 0.5]])
    assert appearance_similarity(det, bank, np.zeros((1, 3), bool)).tolist() == [[1.0, 1.0]]  # no bank: 1
    np.testing.assert_allclose(fuse(ma, np.array([[0.5, 0.5]])), [[0.5, 0.25]])
    assert fuse(None, np.array([[0.3]])).tolist() == [[0.3]]


def test_tracklet_bank_history_virtual_frames_and_futures():
    bank = TrackletBank(window=4, horizon=3)
    bank.add(np.array([[0.0, 0, 10, 10], [50.0, 50, 60, 60]]), np.array([0.9, 0.8]), frame=1, confirmed=False)
    assert bank.ids.tolist() == [0, 0]
    bank.confirm(np.array([1]))
    assert bank.ids.tolist() == [0, 1]
    bank.push_futures(np.array([[[6.0, 5.0], [7.0, 5.0], [8.0, 5.0]], [[55.0, 55.0]] * 3]))
    bank.advance(np.array([[6.0, 5.0], [55.0, 55.0]]))
    bank.observe(np.array([0]), np.array([[2.0, 0, 12, 10]]), np.array([0.7]), frame=2, smoothing=0.5)
    assert bank.centers[0, -2:].tolist() == [[5.0, 5.0], [7.0, 5.0]]
    assert bank.observed[:, -1].tolist() == [True, False] and bank.centers[1, -1].tolist() == [55.0, 55.0]
    assert bank.out_box[0].tolist() == [1.5, 0.0, 11.5, 10.0]  # centre halfway between detection 7 and prediction 6
    assert bank.hits.tolist() == [2, 1] and bank.length.tolist() == [2, 2]
    bank.push_futures(np.zeros((2, 3, 2)))
    pred, valid = bank.current_predictions()
    # age 1: made one frame earlier, two frames ahead
    assert pred[0, 1].tolist() == [7.0, 5.0] and valid[0].tolist() == [True, True, False]
    bank.keep(np.array([False, True]))
    assert len(bank) == 1 and bank.ids.tolist() == [1]


def test_tracklet_bank_smooth_history_stores_the_smoothed_centre():
    bank = TrackletBank(window=4, horizon=2)
    bank.add(np.array([[0.0, 0, 10, 10]]), np.array([0.9]), frame=1, confirmed=True)
    bank.push_futures(np.array([[[6.0, 5.0], [7.0, 5.0]]]))
    bank.advance(np.array([[6.0, 5.0]]))
    bank.observe(np.array([0]), np.array([[2.0, 0, 12, 10]]), np.array([0.7]), 2, smoothing=0.5, smooth_history=True)
    assert bank.centers[0, -1].tolist() == [6.5, 5.0]  # halfway between detection 7 and prediction 6


@pytest.mark.parametrize(
    "field, value",
    [("spatial.sigma", float("nan")), ("spatial.sigma", -1.0), ("smoothing", 1.0), ("refind_similarity", 1.5),
     ("posture_temperature", 0.0), ("appearance_weight", -1.0)],
)  # fmt: skip
def test_a_config_field_out_of_range_is_one_error_naming_it(field, value):
    from sctmot.config import with_overrides
    from sctmot.errors import SctmotError
    from sctmot.tracking import SCTTracker, TrackerConfig

    cfg = with_overrides(TrackerConfig(predictor="cv"), {field: value})
    with pytest.raises(SctmotError, match=f"{field} = .* is out of range"):
        SCTTracker(cfg, image_size=(64, 64))
