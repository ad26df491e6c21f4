"""Training loop: a tiny synthetic swarm is learned far below cv; weights round-trip; resume; CLI."""

import numpy as np
import pytest
import torch

from _motion_helpers import TINY_EQ, TINY_SMTP, tiny_smtp, write_swarm_root
from sctmot.errors import SctmotError
from sctmot.eval.forecast import evaluate_forecast
from sctmot.io import discover_sequences
from sctmot.motion import build_predictor
from sctmot.motion.learned import LearnedPredictor, build_model, load_model, save_model
from sctmot.train.motion import (
    TrainMotionConfig,
    WindowTensors,
    augment,
    balance_weights,
    camera_pan,
    duplicate_frames,
    evaluate_model,
    jitter_history,
    load_windows,
    reverse_time,
    sequence_cv_ade,
    train_motion,
)


@pytest.fixture(scope="module")
def swarm_root(tmp_path_factory):
    return write_swarm_root(tmp_path_factory.mktemp("swarm"), n_seqs=4, n_frames=60)


@pytest.mark.parametrize("kind,model", [("smtp", TINY_SMTP), ("eqmotion", TINY_EQ)])
def test_training_beats_cv_on_curved_swarm(swarm_root, tmp_path, kind, model):
    torch.set_num_threads(1)
    seqs = discover_sequences(swarm_root)
    cfg = TrainMotionConfig(
        predictor=kind,
        history=8,
        horizon=6,
        epochs=6,
        batch_size=8,
        lr=3e-3,
        warmup_steps=10,
        model=model,
        zoom=(1, 1),
        ema_decay=0.0,
    )
    out = tmp_path / f"{kind}.safetensors"
    summary = train_motion(seqs[:3], out, cfg, val_seqs=seqs[3:], progress=False, log=lambda s: None)
    hist = summary["history"]
    assert hist[-1]["train_loss"] < hist[0]["train_loss"]
    best = min(h["ade_px"] for h in hist)
    assert best < 0.65 * hist[0]["cv_ade_px"]  # cv cannot follow the circle
    res = evaluate_forecast(
        seqs[3:], {"m": LearnedPredictor.from_weights(out), "cv": build_predictor("cv", horizon=6)}, 8, 6
    )
    assert res.overall["m"].ade_px == pytest.approx(best, rel=1e-3)  # the saved weights are the best epoch


def test_weights_round_trip(tmp_path):
    torch.manual_seed(0)
    m = build_model("smtp", tiny_smtp(history=4, horizon=3))
    save_model(m, "smtp", tmp_path / "w.safetensors", {"note": "x"})
    m2, kind, extra = load_model(tmp_path / "w.safetensors")
    assert kind == "smtp" and extra == {"note": "x"} and m2.config == m.config
    for (k, v), (k2, v2) in zip(m.state_dict().items(), m2.state_dict().items(), strict=True):
        assert k == k2 and torch.equal(v, v2)
    p = build_predictor("smtp", weights=tmp_path / "w.safetensors")
    assert (p.history, p.horizon) == (4, 3)
    with pytest.raises(SctmotError, match="history=4"):
        build_predictor("smtp", weights=tmp_path / "w.safetensors", history=8)
    with pytest.raises(SctmotError, match="holds 'smtp' weights, expected eqmotion"):
        build_predictor("eqmotion", weights=tmp_path / "w.safetensors")
    (tmp_path / "bad.safetensors").write_bytes(b"not a file")
    with pytest.raises(SctmotError, match="not a readable"):
        load_model(tmp_path / "bad.safetensors")


def test_bundled_weights_load_by_default():
    for name in ("smtp", "eqmotion"):
        p = build_predictor(name)
        assert (p.history, p.horizon) == (8, 12)
        out = p.predict(np.random.default_rng(0).random((1, 50, 8, 2)) * 300, np.ones((1, 50), bool), (640, 480))
        assert out.shape == (1, 50, 12, 2) and np.isfinite(out).all()


def test_augment_flip_and_zoom_preserve_geometry():
    pos = torch.rand(16, 3, 8, 2)
    tgt = torch.rand(16, 3, 4, 2)
    cfg = TrainMotionConfig(flip=True, zoom=(0.5, 2.0))
    p2, t2 = augment(pos, tgt, cfg, torch.Generator().manual_seed(0))
    # an affine map per sample applied to history and target alike: residuals of a joint fit vanish
    for i in range(16):
        src = torch.cat([pos[i], tgt[i]], 1).reshape(-1, 2)
        dst = torch.cat([p2[i], t2[i]], 1).reshape(-1, 2)
        a = torch.cat([src, torch.ones(len(src), 1)], 1)
        sol = torch.linalg.lstsq(a, dst).solution
        torch.testing.assert_close(a @ sol, dst, atol=1e-5, rtol=1e-5)
        assert abs(abs(float(sol[0, 0])) - float(sol[1, 1])) < 1e-4 and abs(float(sol[0, 1])) < 1e-5  # x flip only


def test_resume_continues_from_checkpoint(swarm_root, tmp_path):
    torch.set_num_threads(1)
    seqs = discover_sequences(swarm_root)[:2]
    out = tmp_path / "r.safetensors"
    quiet = {"progress": False, "log": lambda s: None}
    base = {"predictor": "smtp", "history": 8, "horizon": 6, "batch_size": 16, "model": TINY_SMTP}
    train_motion(seqs[:1], out, TrainMotionConfig(epochs=1, **base), val_seqs=seqs[1:], **quiet)
    s = train_motion(seqs[:1], out, TrainMotionConfig(epochs=2, **base), val_seqs=seqs[1:], resume=True, **quiet)
    assert s["epochs"] == 2 and len(s["history"]) == 2  # epoch 1 from the checkpoint, epoch 2 new


def test_time_reversal_windows_are_the_flights_played_backwards(swarm_root):
    seq = discover_sequences(swarm_root)[0]
    gt = seq.load_gt()
    back = reverse_time(gt, seq.info.seq_length)
    assert back.frame.min() == 1 and back.frame.max() == seq.info.seq_length
    fwd, both = load_windows([seq], 8, 6), load_windows([seq], 8, 6, reverse=True)
    assert len(both) == 2 * len(fwd)  # a fully observed sequence has as many windows backwards
    last = both[len(fwd)]  # the first backward window: history = the last 8 frames, reversed
    tracks = {int(i): gt.select(gt.ids == i) for i in np.unique(gt.ids)}
    for k, oid in enumerate(last.ids):
        rows = tracks[int(oid)]
        tail = rows.centers[np.argsort(rows.frame)][-8:][::-1]
        np.testing.assert_allclose(last.positions[k], tail)


def test_duplicate_frames_repeats_every_fifth_or_sixth_frame():
    run = torch.arange(20.0)[None, None, :, None].expand(64, 3, 20, 2).contiguous()  # position = frame index
    gen = torch.Generator().manual_seed(0)
    pos, tgt = duplicate_frames(run[:, :, :8], run[:, :, 8:], 1.0, gen)
    out = torch.cat([pos, tgt], 2)[..., 0]  # (64, 3, 20)
    assert torch.equal(out[:, 0], out[:, 1]) and torch.equal(out[:, 0], out[:, 2])  # the whole swarm
    steps = out[:, 0, 1:] - out[:, 0, :-1]
    assert set(steps.unique().tolist()) == {0.0, 1.0} and out[:, 0, 0].eq(0).all()
    for row in steps:
        gaps = torch.diff(torch.nonzero(row == 0).flatten())
        assert len(gaps) >= 2 and ((gaps == 5) | (gaps == 6)).all() and len(gaps.unique()) == 1
    same = duplicate_frames(run[:, :, :8], run[:, :, 8:], 0.0, gen)
    assert torch.equal(same[0], run[:, :, :8])


def test_jitter_history_scales_with_box_size():
    pos = torch.zeros(4000, 2, 8, 2)
    sizes = torch.ones(4000, 2, 8, 2) * torch.tensor([0.01, 0.1])[None, :, None, None]
    gen = torch.Generator().manual_seed(0)
    assert jitter_history(pos, sizes, 0.0, gen) is pos
    out = jitter_history(pos, sizes, 0.2, gen)
    moved = (out.abs().sum((1, 2, 3)) > 0).float().mean()
    assert 0.4 < float(moved) < 0.6  # half the samples
    ratio = out[:, 1].std() / out[:, 0].std()  # noise proportional to the box size
    assert 8 < float(ratio) < 12


def test_camera_pan_moves_the_whole_swarm_at_one_constant_velocity():
    run = torch.zeros(1000, 3, 20, 2)
    run[..., 0] = torch.arange(20.0)  # the swarm flies along x at 1 px/frame
    mask = torch.tensor([True, True, False]).expand(1000, 3)
    gen = torch.Generator().manual_seed(0)
    pos, tgt = camera_pan(run[:, :, :8], run[:, :, 8:], mask, 1.0, gen)
    out = torch.cat([pos, tgt], 2)
    step = out[:, :, 1:] - out[:, :, :-1]  # (B, N, 19, 2)
    assert torch.allclose(step[:, 0], step[:, 0, :1].expand_as(step[:, 0]), atol=1e-5)  # constant in time
    assert torch.allclose(step[:, 0], step[:, 1], atol=1e-5)  # shared by the swarm
    assert torch.equal(out[:, 2], run[:, 2]) and torch.equal(out[:, :, 7], run[:, :, 7])  # padding, last frame
    pan = torch.linalg.vector_norm(step[:, 0, 0] - torch.tensor([1.0, 0.0]), dim=-1)
    assert 0.4 < float((pan > 0).float().mean()) < 0.6 and float(pan.max()) <= 1.0 + 1e-5  # up to 1x swarm speed
    hist = run[:, :, :8]
    assert camera_pan(hist, run[:, :, 8:], mask, 0.0, gen)[0] is hist  # off


def test_window_tensors_buckets_by_swarm_size(swarm_root):
    data = WindowTensors.from_groups(load_windows(discover_sequences(swarm_root), 8, 6))
    batches = data.batches(7, np.random.default_rng(0))
    assert sorted(np.concatenate(batches).tolist()) == list(range(len(data)))


def test_train_cli(swarm_root, tmp_path):
    from sctmot.cli import main

    out = tmp_path / "cli.safetensors"
    main(["train", "motion", "--data", str(swarm_root), "--predictor", "eqmotion", "--horizon", "6", "--epochs", "1",
          "--out", str(out)])  # fmt: skip
    _, kind, extra = load_model(out)
    assert kind == "eqmotion" and "train motion" in extra["command"] and extra["epoch"] == 1
    with pytest.raises(SystemExit) as e:
        main(["train", "motion", "--data", str(tmp_path / "none"), "--out", str(out)])
    assert e.value.code == 2


def test_balance_weights_equalise_sequences_relative_to_their_cv_error(swarm_root):
    data = WindowTensors.from_sequences(discover_sequences(swarm_root), 8, 6)
    assert sorted(set(data.seq.tolist())) == [0, 1, 2, 3]
    ade = sequence_cv_ade(data)  # (4,) the swarms circle at different rates: cv errs differently
    assert ade.max() > 1.3 * ade.min()
    w = balance_weights(data, 1.0).numpy()
    scored = data.target_mask.sum(1).numpy()
    assert (w * scored).sum() / scored.sum() == pytest.approx(1.0, rel=1e-5)
    per_seq = np.array([w[data.seq == i][0] for i in range(4)])
    assert np.allclose(per_seq * ade, (per_seq * ade)[0], rtol=1e-5)  # weight proportional to 1 / cv ADE
    assert np.allclose(balance_weights(data, 0.0).numpy(), 1.0)


class _CV(torch.nn.Module):
    def forward(self, pos, mask):
        from sctmot.motion.geometry import anchor_forecast

        return anchor_forecast(pos, 6, "cv")


def test_evaluate_model_per_sequence_ratio_of_cv_is_one(swarm_root):
    data = WindowTensors.from_sequences(discover_sequences(swarm_root), 8, 6)
    m = evaluate_model(_CV(), data)
    assert m["seq_ratio"] == pytest.approx(1.0) and m["ade_px"] == pytest.approx(m["cv_ade_px"])


def test_select_by_sequence_ratio_and_keep_epochs(swarm_root, tmp_path):
    torch.set_num_threads(1)
    seqs = discover_sequences(swarm_root)
    cfg = TrainMotionConfig(
        predictor="smtp", history=8, horizon=6, epochs=2, batch_size=8, lr=3e-3, warmup_steps=5, model=TINY_SMTP,
        ema_decay=0.0, balance=1.0, select="sequence", keep_epochs=True,
    )  # fmt: skip
    out = tmp_path / "m.safetensors"
    summary = train_motion(seqs[:2], out, cfg, val_seqs=seqs[2:], progress=False, log=lambda s: None)
    hist = summary["history"]
    best = min(hist, key=lambda h: h["seq_ratio"])
    assert summary["best_epoch"] == best["epoch"] and summary["best_val_ade_px"] == best["ade_px"]
    for e in (1, 2):
        assert load_model(tmp_path / f"m.epoch{e}.safetensors")[2]["epoch"] == e
    assert load_model(out)[2]["epoch"] == best["epoch"]
    with pytest.raises(SctmotError, match="select"):
        train_motion(seqs[:2], tmp_path / "x.safetensors", TrainMotionConfig(select="median"), val_seqs=seqs[2:])
