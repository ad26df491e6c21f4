"""M_A in the tracker: the appearance bank, the tie-break it gives, and motion-only equivalence."""

from __future__ import annotations

import numpy as np

from sctmot.tracking import SCTTracker, TrackerConfig
from sctmot.tracking.tracklet import TrackletBank

EMB = {"a": np.array([[1.0, 0.0, 0.0]]), "b": np.array([[0.0, 1.0, 0.0]])}  # (parts=1, d=3) each


def _box(cx: float) -> list[float]:
    return [cx - 5, 95, cx + 5, 105]


def _run(embeddings: bool, **cfg) -> list[np.ndarray]:
    """Two static UAVs (centres x=100, 110); in frame 7 their detections come 4 px from each other's track."""
    trk = SCTTracker(TrackerConfig(predictor="cv", smoothing=0.0, **cfg), image_size=(320, 240))
    out = []
    for f in range(1, 8):
        xa, xb = (100.0, 110.0) if f < 7 else (106.0, 104.0)
        dets = np.array([_box(xa) + [0.9], _box(xb) + [0.9]])
        emb = np.stack([EMB["a"], EMB["b"]]) if embeddings else None
        out.append(trk.update(dets, emb))
    return out


def _id_at(rows: np.ndarray, cx: float) -> int:
    centres = (rows[:, 0] + rows[:, 2]) / 2
    return int(rows[np.argmin(abs(centres - cx)), 4])


def test_appearance_keeps_identities_where_motion_alone_swaps_them():
    first = _run(False)[0]
    a, b = _id_at(first, 100.0), _id_at(first, 110.0)
    motion = _run(False)[-1]
    assert (_id_at(motion, 104.0), _id_at(motion, 106.0)) == (a, b)  # nearest track wins: the two swap
    with_app = _run(True)[-1]
    assert (_id_at(with_app, 106.0), _id_at(with_app, 104.0)) == (a, b)  # the look decides


def test_appearance_weight_zero_is_the_motion_only_tracker():
    for x, y in zip(_run(True, appearance_weight=0.0), _run(False), strict=True):
        np.testing.assert_array_equal(x, y)


def test_the_bank_keeps_confident_embeddings_beyond_the_window():
    bank = TrackletBank(window=4, horizon=2, embed_dim=3, parts=1)
    bank.add(np.array([[0.0, 0, 10, 10]]), np.array([0.9]), 1, True, EMB["a"][None])
    for _ in range(2, 12):  # never seen again: ten frames of predictions
        bank.advance(bank.centers[:, -1])
    assert bank.embed_valid.sum() == 1 and np.allclose(bank.embeds[0, -1], EMB["a"])
    bank.observe(np.array([0]), np.array([[0.0, 0, 10, 10]]), np.array([0.9]), 12, EMB["b"][None])
    assert bank.embed_valid[0].tolist() == [False, False, True, True]


def test_low_confidence_matches_do_not_enter_the_bank():
    trk = SCTTracker(TrackerConfig(predictor="cv", smoothing=0.0), image_size=(320, 240))
    emb = EMB["a"][None]
    trk.update(np.array([_box(100.0) + [0.9]]), emb)
    trk.update(np.array([_box(100.0) + [0.3]]), emb)  # matched by IoU in the low-confidence stage
    assert trk.bank is not None and int(trk.bank.embed_valid.sum()) == 1


def test_a_lost_uav_that_reappears_outside_the_gate_is_refound_by_appearance():
    def run(refind: float) -> list[np.ndarray]:
        cfg = TrackerConfig(predictor="cv", smoothing=0.0, refind_similarity=refind, report_lost=0)
        trk = SCTTracker(cfg, image_size=(320, 240))
        out = []
        for f in range(1, 16):
            if 5 <= f < 10:  # A missed for 5 frames, then seen 30 px away (beyond M_S's gate)
                dets, emb = np.array([_box(200.0) + [0.9]]), EMB["b"][None]
            else:
                xa = 100.0 if f < 5 else 130.0
                dets, emb = np.array([_box(xa) + [0.9], _box(200.0) + [0.9]]), np.stack([EMB["a"], EMB["b"]])
            out.append(trk.update(dets, emb))
        return out

    a = _id_at(run(0.0)[0], 100.0)
    assert _id_at(run(0.0)[-1], 130.0) != a  # without re-find: a new id
    assert _id_at(run(0.9)[-1], 130.0) == a


def test_embeddings_without_identity_change_nothing():
    """One look for the whole swarm: M_A is 1 everywhere and the re-find stage finds no distinct match."""

    def run(same: bool) -> list[np.ndarray]:
        trk = SCTTracker(TrackerConfig(predictor="cv"), image_size=(320, 240))
        rng = np.random.default_rng(0)
        out = []
        for f in range(1, 40):
            xs = [100.0 + 2 * f, 140.0 - f, 60.0 + (30 if f > 20 else 0)]  # the third jumps beyond the gate
            keep = rng.random(3) > 0.2
            dets = np.array([_box(x) + [0.9] for x, k in zip(xs, keep, strict=True) if k]).reshape(-1, 5)
            emb = np.tile(EMB["a"], (len(dets), 1, 1)) if same else None
            out.append(trk.update(dets, emb))
        return out

    for x, y in zip(run(True), run(False), strict=True):
        np.testing.assert_array_equal(x, y)
