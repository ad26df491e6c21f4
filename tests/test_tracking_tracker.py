"""SCTTracker behaviour: perfect detections, missed frames, crossings, low-confidence FPs, edge cases, errors."""

from __future__ import annotations

import numpy as np
import pytest

from _tracking_helpers import gt_frames, ids_of_truth, linear_scene, run
from sctmot.bench.backend import run_tracker
from sctmot.errors import SctmotError
from sctmot.eval import evaluate_tables
from sctmot.io import MotTable, SeqInfo, discover_sequences
from sctmot.motion import MotionPredictor
from sctmot.tracking import SCTTracker, TrackerConfig
from sctmot.tracking.sequence import tracks_to_table
from sctmot.tracking.similarity import SpatialParams


def make(predictor: str = "cv", **kw) -> SCTTracker:
    return SCTTracker(TrackerConfig(predictor=predictor, **kw), image_size=(640, 480))


def hota(gt: MotTable, info: SeqInfo, outputs: list[np.ndarray]) -> float:
    rows = [np.concatenate([np.full((len(o), 1), f), o], 1) for f, o in enumerate(outputs, 1) if len(o)]
    res = tracks_to_table(np.concatenate(rows))
    return evaluate_tables({info.name: (gt, info)}, {info.name: res})["combined"]["HOTA"]


def test_perfect_detections_synthetic_hota_100():
    gt = linear_scene([(50, 50), (300, 60), (100, 300), (500, 400)], [(2, 1), (-1.5, 2), (3, -0.5), (-2, -2)], 60)
    info = SeqInfo("SYN", 60, 640, 480)
    # smoothing=0: reported boxes are the detections (smoothing deliberately moves them towards the prediction)
    assert hota(gt, info, run(make(smoothing=0.0), gt_frames(gt, 60))) == pytest.approx(100.0)
    assert hota(gt, info, run(make(), gt_frames(gt, 60))) > 99.0


@pytest.mark.parametrize("predictor", ["cv", "kalman"])
def test_perfect_detections_uavswarm_hota_100(uavswarm_root, predictor):
    # min_hits=1: with perfect detections there is no false positive to hold back, so a UAV that
    # enters after frame 1 is reported from its first frame (the default min_hits=2 drops that frame);
    # smoothing=0 reports the detection boxes themselves; report_lost=0 stops reporting UAVs that left.
    # (Some UAVSwarm gt cannot give 100 to any online tracker: UAVSwarm-53 swaps two ids' boxes at
    # frame 37, UAVSwarm-69 loses id 2 for 87 frames.)
    for seq in discover_sequences(uavswarm_root, ["UAVSwarm-03", "UAVSwarm-15"]):
        gt = seq.load_gt()
        cfg = TrackerConfig(predictor=predictor, min_hits=1, smoothing=0.0, report_lost=0)
        trk = SCTTracker(cfg, (seq.info.im_width, seq.info.im_height))
        run_res = run_tracker(lambda info, t=trk: t, {seq.name: (gt_frames(gt, seq.info.seq_length), seq.info)})
        scores = evaluate_tables({seq.name: (gt, seq.info)}, run_res.results)["combined"]
        assert scores["HOTA"] == pytest.approx(100.0), seq.name
        assert scores["IDSW"] == 0


def test_uav_missed_for_5_frames_keeps_its_id():
    gt = linear_scene([(50, 100), (50, 300)], [(4, 0.5), (3, -0.5)], 40)
    frames = gt_frames(gt, 40)
    for f in range(15, 20):  # frames 16..20: UAV 1 is not detected
        keep = np.abs((frames[f][:, 1] + frames[f][:, 3]) / 2 - (100 + 0.5 * f)) > 5
        frames[f] = frames[f][keep]
        assert len(frames[f]) == 1
    outputs = run(make(report_lost=0), frames)
    ids1 = ids_of_truth(outputs, gt, 1)
    assert len(ids1) == 35 and set(ids1) == {1}
    assert set(ids_of_truth(outputs, gt, 2)) == {2}
    assert all(len(o) == 1 for o in outputs[15:20])
    # report_lost=3: the missed UAV is still reported for 3 frames, at its predicted position
    outputs = run(make(report_lost=3), frames)
    assert [len(o) for o in outputs[14:21]] == [2, 2, 2, 2, 1, 1, 2]
    assert len(ids_of_truth(outputs, gt, 1, max_dist=2.0)) == 38 and set(ids_of_truth(outputs, gt, 1)) == {1}


@pytest.mark.parametrize("predictor", ["cv", "kalman", "smtp"])
def test_crossing_uavs_keep_their_ids(predictor):
    # two UAVs on an X: they meet (same centre) at frame 21 and part again
    gt = linear_scene([(100, 100), (100, 260)], [(6, 4), (6, -4)], 40, size=14)
    outputs = run(make(predictor), gt_frames(gt, 40))
    ids1, ids2 = ids_of_truth(outputs, gt, 1), ids_of_truth(outputs, gt, 2)
    assert set(ids1[:18]) == {1} and set(ids1[-18:]) == {1}
    assert set(ids2[:18]) == {2} and set(ids2[-18:]) == {2}


def test_low_confidence_false_positives_do_not_start_tracklets():
    rng = np.random.default_rng(0)
    gt = linear_scene([(100, 100)], [(2, 0)], 30)
    frames = gt_frames(gt, 30, score=0.9)
    trk = make()
    for f, d in enumerate(frames):
        xy = rng.uniform(200, 450, (4, 2))
        fps = np.concatenate([xy, xy + 10, np.full((4, 1), 0.3)], 1)  # below high_thresh = 0.5
        if f == 0:
            fps = np.zeros((0, 5))  # first frame: only the real UAV
        out = trk.update(np.concatenate([d, fps]))
        assert out[:, 4].tolist() == [1.0]
    only_low = make()
    assert all(len(only_low.update(np.array([[10, 10, 20, 20, 0.3]]))) == 0 for _ in range(10))


def test_low_confidence_detection_continues_a_tracklet_seen_at_t_minus_1():
    gt = linear_scene([(100, 100)], [(2, 0)], 20)
    frames = gt_frames(gt, 20, score=0.9)
    frames[10][:, 4] = 0.3
    out = run(make(), frames)
    assert out[10][:, 4].tolist() == [1.0] and out[10][0, 5] == pytest.approx(0.3)


def test_one_frame_high_confidence_false_positive_is_not_reported():
    gt = linear_scene([(100, 100)], [(2, 0)], 20)
    frames = gt_frames(gt, 20, score=0.9)
    frames[8] = np.concatenate([frames[8], [[400, 400, 412, 412, 0.95]]])
    out = run(make(), frames)
    assert all(o[:, 4].tolist() == [1.0] for o in out)


def test_empty_frames_and_single_detections():
    trk = make(smoothing=0.0, report_lost=0)
    assert trk.update(np.zeros((0, 5))).shape == (0, 6)
    assert trk.update(None).shape == (0, 6)
    out = trk.update(np.array([[10.0, 10, 22, 22, 0.9]]))  # first frame with a detection: initialised
    assert out.tolist() == [[10.0, 10.0, 22.0, 22.0, 1.0, 0.9]]
    assert trk.update(np.zeros((0, 5))).shape == (0, 6)
    out = trk.update(np.array([[11.0, 10, 23, 22, 0.8, 0]]))  # a class column is accepted
    assert out[:, 4].tolist() == [1.0]
    assert trk.frame == 5


def test_frame_numbers_skip_and_reset():
    trk = make()
    trk.update(np.array([[10.0, 10, 22, 22, 0.9]]), frame=3)
    out = trk.update(np.array([[14.0, 10, 26, 22, 0.9]]), frame=6)  # frames 4, 5 count as empty
    assert out[:, 4].tolist() == [1.0] and trk.frame == 6
    with pytest.raises(SctmotError, match="frame 6: frames must increase"):
        trk.update(None, frame=6)
    trk.reset()
    assert trk.frame == 0 and trk.update(np.array([[0.0, 0, 5, 5, 0.9]]))[:, 4].tolist() == [1.0]


@pytest.mark.parametrize(
    "bad, what",
    [
        ([[10, 10, 20, np.nan, 0.9]], "NaN or infinite"),
        ([[10, 10, 20, 20, np.inf]], "NaN or infinite"),
        ([[20, 10, 10, 20, 0.9]], "inverted or empty"),
        ([[10, 20, 20, 20, 0.9]], "inverted or empty"),
        ([[10, 10, 20, 20]], r"\(N, 5\|6\)"),
    ],
)
def test_bad_detections_get_a_clear_error_naming_the_frame(bad, what):
    trk = make()
    trk.update(np.array([[0.0, 0, 5, 5, 0.9]]))
    with pytest.raises(SctmotError, match=rf"frame 2: .*{what}"):
        trk.update(np.array(bad, dtype=float))


def test_iou_association_tracks_what_overlaps_and_loses_what_jumps():
    # the general IoU base (association=iou): 20 px UAVs moving 3 px/frame overlap their forecast box and keep ids
    gt = linear_scene([(50, 50), (300, 60), (100, 300)], [(3, 1), (-2, 2), (3, -1)], 40, size=20)
    info = SeqInfo("SYN", 40, 640, 480)
    assert hota(gt, info, run(make(association="iou", smoothing=0.0), gt_frames(gt, 40))) == pytest.approx(100.0)
    # a 4 px UAV that starts moving 3 px/frame: IoU 0.14 with its still forecast, then a new id; M_S keeps it
    x = 100.0 + 3.0 * np.clip(np.arange(30) - 19, 0, None)  # still, then 3 px/frame from frame 21
    box = np.stack([x - 2, np.full(30, 98.0), np.full(30, 4.0), np.full(30, 4.0)], 1)
    turn = MotTable.from_arrays(np.arange(1.0, 31), np.ones(30), box)
    runs = {a: run(make(association=a), gt_frames(turn, 30)) for a in ("iou", "spatial")}
    ids = {a: {int(i) for o in out for i in o[:, 4]} for a, out in runs.items()}
    assert len(ids["spatial"]) == 1 and len(ids["iou"]) > 1


def test_bad_association_is_one_error():
    with pytest.raises(SctmotError, match="association = 'giou' must be spatial or iou"):
        make(association="giou")


def test_bad_embeddings_and_config():
    trk = make()
    with pytest.raises(SctmotError, match="frame 1: embeddings must be"):
        trk.update(np.array([[0.0, 0, 5, 5, 0.9]]), embeddings=np.zeros((2, 8)))
    with pytest.raises(SctmotError, match="low_thresh"):
        make(low_thresh=0.7, high_thresh=0.5)


class SpyPredictor(MotionPredictor):
    """Constant position; records the batch shapes it is called with."""

    history, horizon = 8, 12

    def __init__(self) -> None:
        self.calls: list[tuple[int, ...]] = []

    def predict(self, positions, mask, image_size, embeddings=None, sizes=None):
        self.calls.append(positions.shape)
        return np.repeat(positions[:, :, -1:], self.horizon, axis=2)


def test_all_long_tracklets_go_through_one_batched_predict_call_per_frame():
    n = 40
    starts = [(20 + 14 * (i % 20), 40 + 200 * (i // 20)) for i in range(n)]
    gt = linear_scene(starts, [(0.0, 0.5)] * n, 20, size=8)
    spy = SpyPredictor()
    trk = SCTTracker(TrackerConfig(predictor="cv"), (640, 480), predictor=spy)
    out = run(trk, gt_frames(gt, 20))
    assert len(out[-1]) == n
    # frames 9..20 have 8 frames of history: one call per frame with the whole swarm (B=1, N=40, T=8)
    assert spy.calls == [(1, n, 8, 2)] * 12


def test_appearance_separates_uavs_that_swap_places():
    # two UAVs exchange positions between frames 10 and 11; motion alone would keep the positions
    gt = linear_scene([(100, 100), (130, 100)], [(0, 0), (0, 0)], 20)
    frames = gt_frames(gt, 20)
    emb = np.array([[1.0, 0.0], [0.0, 1.0]])
    embs = [emb if f < 10 else emb[::-1] for f in range(20)]
    trk = make(spatial=SpatialParams(sigma=3.0, gate=5.0), smoothing=0.0)
    outs = [trk.update(d, e) for d, e in zip(frames, embs, strict=True)]
    assert outs[5][:, 4].tolist() == [1.0, 2.0] and outs[5][0, 0] == 94
    assert outs[15][0, 0] == 124  # id 1 (embedding [1, 0]) is now the right-hand UAV


def test_tracker_loads_the_bundled_weights_once_and_a_rewritten_file_again(tmp_path, monkeypatch):
    """``weights=None`` loads ``weights/<kind>.safetensors``; trackers share one loaded predictor per file."""
    import os

    import sctmot.io.weights
    import sctmot.motion.learned as learned
    from _motion_helpers import tiny_smtp
    from sctmot.models.smtp import SMTP
    from sctmot.tracking import shared_predictor

    learned.save_model(SMTP(tiny_smtp(decoder_hidden=16)), "smtp", tmp_path / "smtp.safetensors")
    monkeypatch.setattr(sctmot.io.weights, "BUNDLED_DIR", tmp_path)
    first = SCTTracker(TrackerConfig()).motion.predictor
    assert first.model.config.decoder_hidden == 16
    assert SCTTracker(TrackerConfig()).motion.predictor is first is shared_predictor("smtp")
    learned.save_model(SMTP(tiny_smtp(decoder_hidden=24)), "smtp", tmp_path / "smtp.safetensors")
    os.utime(tmp_path / "smtp.safetensors", ns=(1, 1))  # a new modification time, whatever the clock's resolution
    assert SCTTracker(TrackerConfig()).motion.predictor.model.config.decoder_hidden == 24
    with pytest.raises(SctmotError, match="unknown argument"):
        SCTTracker(TrackerConfig(predictor="kalman", weights=str(tmp_path / "smtp.safetensors")))


def test_a_long_frame_gap_is_jumped_with_the_same_result():
    """A jump of 10**6 frames costs what the lost-track buffer costs, and gives what stepping every frame gives."""
    import time

    dets = np.array([[10.0, 10, 20, 20, 0.9]])
    a, b = (SCTTracker(TrackerConfig(predictor="cv", max_lost=5), (100, 100)) for _ in range(2))
    for f in (1, 2, 3):
        a.update(dets, frame=f)
        b.update(dets, frame=f)
    for f in range(4, 20):
        b.update(np.zeros((0, 5)), frame=f)
    t = time.perf_counter()
    out_a = a.update(dets, frame=10**6)
    assert time.perf_counter() - t < 1.0
    assert np.array_equal(out_a, b.update(dets, frame=20)) and a.bank.next_id == b.bank.next_id


@pytest.mark.parametrize(
    "dets, message",
    [
        (np.array([[1.0, 1, 5, 5, 1.5]]), "score 1.5, outside"),
        (np.array([[1.0, 1, 5, 5, -0.1]]), "outside"),
        ([["a", "b", "c", "d", "e"]], "must be numbers"),
        ([[1.0, 1, 5, 5, 0.9], [1.0, 2]], "must be numbers"),  # ragged rows
    ],
)
def test_update_rejects_bad_scores_and_text(dets, message):
    trk = SCTTracker(TrackerConfig(predictor="cv"), (64, 48))
    with pytest.raises(SctmotError, match=message):
        trk.update(dets)


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"spatial": {"sigma": 1.0}}, "spatial must be a SpatialParams"),
        ({"high_thresh": "0.5"}, "high_thresh: expected a value like 0.5"),
        ({"window": 2.5}, "window: expected a value like 16"),
        ({"max_lost": float("nan")}, "max_lost"),
        ({"min_hits": float("inf")}, "min_hits"),
        ({"smooth_history": "no"}, "smooth_history"),
        ({"fallback": "smtp"}, "must be an analytic predictor"),
    ],
)
def test_a_config_set_from_python_is_checked_for_types_too(fields, message):
    """``TrackerConfig(max_lost=nan).check()`` passed and dropped every track; ``window=2.5`` failed deep inside."""
    from sctmot.errors import SctmotError

    with pytest.raises(SctmotError, match=message):
        TrackerConfig(**fields).check()


@pytest.mark.parametrize("frame", [float("nan"), float("inf"), "a", 2.7, 0, 1e20, 2**31])
def test_update_refuses_a_frame_number_that_is_no_whole_number(frame):
    from sctmot.errors import SctmotError

    tracker = SCTTracker(TrackerConfig(predictor="cv"), image_size=(640, 480))
    with pytest.raises(SctmotError, match="frame number"):
        tracker.update(np.zeros((0, 5)), frame=frame)


def _two_frames() -> SCTTracker:
    """A tracker with two confirmed tracklets (cv, two frames seen)."""
    trk = make(min_hits=1)
    for f in (1, 2):
        trk.update(np.array([[10.0 + f, 10, 30 + f, 30, 0.9], [100, 50, 120, 70, 0.8]]))
    return trk


@pytest.mark.parametrize(
    ("a", "message"),
    [
        (np.array([[1, 0, np.nan], [0, 1, 0]]), "NaN or infinite"),
        (np.array([[1, 0, np.inf], [0, 1, 0]]), "NaN or infinite"),
        (np.zeros((2, 3)), "singular"),
        (np.array([[1, 0, 0], [0, 1, 0], [1e-3, 0, 1]]), "homography"),
        (np.eye(4), "shape \\(4, 4\\)"),
        (np.eye(2), "shape \\(2, 2\\)"),
        ("x", "got str"),
        (None, "got NoneType"),
        ([[1, 0, "a"], [0, 1, 0]], "got list"),
    ],
)
def test_apply_camera_motion_refuses_what_is_no_finite_affine(a, message):
    trk = _two_frames()
    with pytest.raises(SctmotError, match=f"camera motion a: .*{message}"):
        trk.apply_camera_motion(a)
    assert len(trk.update(np.array([[13.0, 10, 33, 30, 0.9], [100, 50, 120, 70, 0.8]]))) == 2  # nothing was warped


def test_apply_camera_motion_takes_a_3x3_affine_and_a_tensor_as_its_top_rows():
    import torch

    shift = np.array([[1.0, 0, 5], [0, 1, 0], [0, 0, 1]])
    a, b, c = _two_frames(), _two_frames(), _two_frames()
    a.apply_camera_motion(shift[:2])
    b.apply_camera_motion(shift)
    c.apply_camera_motion(torch.tensor(shift[:2], requires_grad=True))
    np.testing.assert_array_equal(a.predict()[1], b.predict()[1])
    np.testing.assert_array_equal(a.predict()[1], c.predict()[1])


def test_embeddings_of_no_width_or_text_are_refused_and_tensors_taken():
    import torch

    dets = np.array([[0.0, 0, 5, 5, 0.9], [10, 10, 20, 20, 0.9]])
    with pytest.raises(SctmotError, match="frame 1: embeddings must be .* d >= 1, got \\(2, 0\\)"):
        make().update(dets, np.zeros((2, 0)))
    with pytest.raises(SctmotError, match="frame 1: embeddings must be .*, got str"):
        make().update(dets, "abc")
    want = make(min_hits=1).update(dets, np.eye(2, 8))
    got = make(min_hits=1).update(torch.tensor(dets, requires_grad=True), torch.eye(2, 8, requires_grad=True))
    np.testing.assert_array_equal(got, want)


def test_embeddings_that_start_after_the_first_frame_say_so():
    trk = make()
    dets = np.array([[0.0, 0, 5, 5, 0.9], [10, 10, 20, 20, 0.9]])
    trk.update(dets)
    trk.update(dets)
    with pytest.raises(SctmotError, match="frame 3: embeddings must be given from the first frame with detections on"):
        trk.update(dets, np.ones((2, 16)))
