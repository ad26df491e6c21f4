"""Stage 3: a tracklet's prior teaches TG-STFF to raise the objectness where it points, on a frame that shows
nothing; clip priors come from the gt of the T frames before."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from sctmot.io.mot import discover_sequences
from sctmot.models.detector import Detector, DetectorConfig, load_detector
from sctmot.models.detector.assign import SimOTAAssigner
from sctmot.models.detector.loss import DetectionLoss
from sctmot.models.fusion import TrackPriors
from sctmot.motion import MotionPredictor, build_predictor
from sctmot.sim import simulate_dataset
from sctmot.train.fusion import TrainFusionConfig, cache_sequence, cached_sequence, clip_priors, clip_starts


@pytest.mark.parametrize("fusion", ["tgstff", "ima"])
def test_a_prior_raises_the_objectness_at_its_predicted_position_after_a_short_training(fusion):
    """The bundled detector (a trained head) with a fresh fusion module; only the fusion trains."""
    torch.manual_seed(0)
    det = load_detector("detector-nano-synthswarm", input_size=(64, 64), fusion=fusion, fusion_kwargs={"history": 1})
    for name, p in det.named_parameters():
        p.requires_grad_(name.startswith("fusion."))
    image = torch.full((1, 3, 64, 64), 114.0)  # an empty grey frame: nothing for the detector to see
    feats = [f.detach() for f in det.features(image)]
    box = torch.tensor([[36.0, 20.0, 8.0, 8.0]])  # cx, cy, w, h: the UAV the frame does not show
    hist = [torch.zeros(1, 1, 1, f.shape[1]) for f in feats]
    priors = TrackPriors(box[None, :, :2], box[None, :, 2:], torch.ones(1, 1, dtype=torch.bool), hist, (8, 16, 32))
    cell = int(((box[0, 1] // 8) * 8 + box[0, 0] // 8).item())  # the stride-8 anchor at the box centre

    def objectness() -> float:
        with torch.no_grad():
            return float(det.head(det.fusion(feats, priors), (8, 16, 32)).obj_logits[0, cell])

    before = objectness()
    loss_fn = DetectionLoss(5.0, SimOTAAssigner())
    opt = torch.optim.AdamW([p for p in det.parameters() if p.requires_grad], lr=1e-2)
    for _ in range(40):
        out = det.head(det.fusion(feats, priors), (8, 16, 32))
        loss = loss_fn(out, [box], [torch.zeros(1, dtype=torch.long)])["total"]
        opt.zero_grad()
        loss.backward()
        opt.step()
    after = objectness()
    with torch.no_grad():
        unfused = float(det.head(feats, (8, 16, 32)).obj_logits[0, cell])
    assert after > before + 1.0 and after > unfused + 1.0


def test_clip_priors_hold_the_t_frames_before_of_the_identities_present_throughout(tmp_path):
    simulate_dataset(tmp_path, "mini", seed=4, sequences=1, frames=10)
    seq = discover_sequences(tmp_path)[0]
    det = Detector(DetectorConfig.preset("nano", input_size=(128, 96))).eval()
    clip = cache_sequence(det, seq)
    starts = clip_starts([clip], 3)
    assert starts and all(t > 3 for _, t in starts)
    _, t = starts[0]
    cfg = TrainFusionConfig(history=3, noise=0.0, drop=0.0, forecast_share=0.0, ghosts=0.0)
    pri, gt = clip_priors(clip, t, cfg, np.random.default_rng(0), (8, 16, 32))
    n = int(pri.mask.sum())
    assert n >= 1 and [tuple(h.shape) for h in pri.history] == [(1, n, 3, c) for c in (64, 128, 256)]
    assert len(gt) == len(clip.ids[t])
    first = int(sorted(set(clip.ids[t].tolist()) & set(clip.ids[t - 1].tolist()))[0])
    k = int(np.flatnonzero(clip.ids[t - 1] == first)[0])
    assert torch.equal(pri.history[0][0, 0, -1], clip.rois[t - 1][0][k])  # the last history frame is t-1
    first_run = cached_sequence(det, seq, tmp_path / "cache", "key")
    again = cached_sequence(det, seq, tmp_path / "cache", "key")  # read back from the file
    assert sorted(again.rois) == sorted(clip.rois) and all(
        torch.equal(x, y) for f in clip.rois for x, y in zip(first_run.rois[f], again.rois[f], strict=True)
    )
    assert all(np.array_equal(first_run.boxes[f], again.boxes[f]) for f in clip.boxes)  # bit-exact boxes


@pytest.mark.parametrize("garbage", [b"\xff" * 64, b""], ids=["garbage", "empty"])
def test_an_unreadable_cache_file_is_computed_again_and_replaced_with_a_warning(garbage, tmp_path):
    """A garbage ``CACHE/SEQ.safetensors`` (cut short, or another file of that name) raised safetensors' "header
    too large" from train fusion."""
    simulate_dataset(tmp_path / "d", "mini", seed=4, sequences=1, frames=3)
    seq = discover_sequences(tmp_path / "d")[0]
    det = Detector(DetectorConfig.preset("nano", input_size=(64, 64))).eval()
    path = tmp_path / "cache" / f"{seq.name}.safetensors"
    path.parent.mkdir()
    path.write_bytes(garbage)
    with pytest.warns(UserWarning, match=f"{path}: unreadable fusion cache file .*computed again and replaced"):
        first = cached_sequence(det, seq, tmp_path / "cache", "key")
    again = cached_sequence(det, seq, tmp_path / "cache", "key")  # the file replaced: read back, no warning
    assert sorted(again.boxes) == sorted(first.boxes) and path.read_bytes() != garbage


def _mini_clip(tmp_path, history: int):
    simulate_dataset(tmp_path, "mini", seed=4, sequences=1, frames=12)
    seq = discover_sequences(tmp_path)[0]
    clip = cache_sequence(Detector(DetectorConfig.preset("nano", input_size=(128, 96))).eval(), seq)
    return clip, clip_starts([clip], history)[-1][1]


def _centres(clip, frame: int, ids: list[int]) -> np.ndarray:
    pos = {int(i): k for k, i in enumerate(clip.ids[frame].tolist())}
    b = clip.boxes[frame][[pos[i] for i in ids]]
    return (b[:, :2] + b[:, 2:]) / 2


def test_forecast_priors_are_the_predictors_forecast_from_the_gt_history(tmp_path):
    """With no noise, cv-last's forecast is the extrapolation 2 c_{t-1} - c_{t-2} of the right frames and
    identities; the sizes are those of t-1. (cv-last commutes with the letterbox: the mapping is checked below.)"""
    clip, t = _mini_clip(tmp_path, 3)
    cfg = TrainFusionConfig(history=3, noise=0.0, drop=0.0, forecast_share=1.0, predictor="cv-last", ghosts=0.0)
    pri, _ = clip_priors(clip, t, cfg, np.random.default_rng(0), (8, 16, 32), build_predictor("cv-last"))
    ids = sorted(set.intersection(*(set(clip.ids[f].tolist()) for f in range(t - 3, t + 1))))
    expect = 2 * _centres(clip, t - 1, ids) - _centres(clip, t - 2, ids)
    np.testing.assert_allclose(pri.positions[0].numpy(), expect, atol=1e-3)
    pos = {int(i): k for k, i in enumerate(clip.ids[t - 1].tolist())}
    last = clip.boxes[t - 1][[pos[i] for i in ids]]
    np.testing.assert_allclose(pri.sizes[0].numpy(), last[:, 2:] - last[:, :2], atol=1e-4)
    plain = TrainFusionConfig(history=3, noise=0.0, drop=0.0, forecast_share=0.0, ghosts=0.0)
    gt_only, _ = clip_priors(clip, t, plain, np.random.default_rng(0), (8, 16, 32), build_predictor("cv-last"))
    np.testing.assert_allclose(gt_only.positions[0].numpy(), _centres(clip, t, ids), atol=1e-4)  # share 0: the gt


def test_ghost_priors_point_away_from_every_uav_and_carry_a_real_history(tmp_path):
    clip, t = _mini_clip(tmp_path, 2)
    cfg = TrainFusionConfig(history=2, noise=0.0, drop=0.0, forecast_share=0.0, ghosts=1.0)
    pri, gt = clip_priors(clip, t, cfg, np.random.default_rng(1), (8, 16, 32))
    n = len(sorted(set.intersection(*(set(clip.ids[f].tolist()) for f in range(t - 2, t + 1)))))
    m = int(pri.mask.sum())
    assert n < m <= 2 * n  # every tracklet drew a ghost; a few may find no free place
    ghosts, sizes = pri.positions[0, n:].numpy(), pri.sizes[0, n:].numpy()
    reach = 2 * np.sqrt(sizes.prod(-1))
    gap = np.linalg.norm(ghosts[:, None] - gt[None, :, :2].numpy(), axis=-1).min(1)
    assert (gap >= reach - 1e-4).all()
    lo, hi = (
        np.asarray(clip.letterbox.pad),
        np.asarray(clip.letterbox.pad)
        + clip.letterbox.scale * np.array([clip.seq.info.im_width, clip.seq.info.im_height]),
    )
    assert ((ghosts >= lo) & (ghosts <= hi)).all()
    own = pri.history[0][0, :n]
    assert all(any(torch.equal(h, o) for o in own) for h in pri.history[0][0, n:])  # a tracklet's real history


def test_forecast_priors_run_the_predictor_in_image_pixels(tmp_path):
    """A predictor that answers the image centre: the prior lands on the image centre in the detector's input."""

    class Centre(MotionPredictor):
        def predict(self, positions, mask, image_size, embeddings=None, sizes=None):
            assert positions.max() <= max(image_size)  # image pixels in
            out = np.zeros((*positions.shape[:2], 1, 2))
            out[...] = np.asarray(image_size) / 2
            return out

    clip, t = _mini_clip(tmp_path, 2)
    cfg = TrainFusionConfig(history=2, noise=0.0, drop=0.0, forecast_share=1.0, ghosts=0.0)
    pri, _ = clip_priors(clip, t, cfg, np.random.default_rng(0), (8, 16, 32), Centre())
    lb, info = clip.letterbox, clip.seq.info
    expect = np.array([info.im_width, info.im_height]) / 2 * lb.scale + np.asarray(lb.pad)
    np.testing.assert_allclose(pri.positions[0].numpy(), np.broadcast_to(expect, pri.positions[0].shape), atol=1e-4)


def test_the_head_trains_at_its_own_learning_rate(tmp_path):
    """``train_head`` with ``head_lr`` far below ``lr``: the head barely moves while the fusion trains."""
    from sctmot.models.detector import save_detector
    from sctmot.train.fusion import train_fusion

    simulate_dataset(tmp_path, "mini", seed=3, sequences=1, frames=12)
    seqs = discover_sequences(tmp_path)
    torch.manual_seed(0)
    start = Detector(DetectorConfig.preset("nano", input_size=(128, 96)))
    save_detector(start, tmp_path / "d.safetensors")
    moved = {}
    for head_lr in (None, 1e-9):
        cfg = TrainFusionConfig(detector=str(tmp_path / "d.safetensors"), history=2, epochs=1, steps_per_epoch=3,
                                val_clips=2, train_head=True, head_lr=head_lr, lr=1e-2, warmup_steps=0,
                                forecast_share=0.0)  # fmt: skip
        out = tmp_path / f"f-{head_lr}.safetensors"
        train_fusion(seqs, out, cfg, progress=False, log=None)
        trained = load_detector(out)
        before = start.state_dict()
        moved[head_lr] = max(float((a - before[n]).abs().max()) for n, a in trained.state_dict().items()
                             if n.startswith("head.") and a.is_floating_point())  # fmt: skip
    assert moved[None] > 1e-4 and moved[1e-9] < 1e-6


def test_the_identity_fusion_trains_the_head_alone_and_refuses_to_train_nothing(tmp_path):
    from sctmot.errors import SctmotError
    from sctmot.models.detector import save_detector
    from sctmot.train.fusion import train_fusion

    simulate_dataset(tmp_path, "mini", seed=3, sequences=1, frames=12)
    seqs = discover_sequences(tmp_path)
    save_detector(Detector(DetectorConfig.preset("nano", input_size=(128, 96))), tmp_path / "d.safetensors")
    cfg = TrainFusionConfig(detector=str(tmp_path / "d.safetensors"), fusion="identity", history=2, epochs=1,
                            steps_per_epoch=2, val_clips=2, forecast_share=0.0, train_head=False)  # fmt: skip
    with pytest.raises(SctmotError, match="no weights; add --train-head"):
        train_fusion(seqs, tmp_path / "f.safetensors", cfg, progress=False, log=None)
    cfg.train_head = True
    train_fusion(seqs, tmp_path / "f.safetensors", cfg, progress=False, log=None)
    assert load_detector(tmp_path / "f.safetensors").cfg.fusion == "identity"


def test_a_step_with_a_non_finite_gradient_is_skipped_and_a_run_of_them_stops_the_training(tmp_path, monkeypatch):
    """A NaN gradient (PyTorch's CPU attention backward gave one on finite inputs) must not reach the weights."""
    from sctmot.errors import SctmotError
    from sctmot.models.detector import save_detector
    from sctmot.train import fusion as stage3

    simulate_dataset(tmp_path, "mini", seed=3, sequences=1, frames=12)
    seqs = discover_sequences(tmp_path)
    save_detector(Detector(DetectorConfig.preset("nano", input_size=(128, 96))), tmp_path / "d.safetensors")
    cfg = TrainFusionConfig(detector=str(tmp_path / "d.safetensors"), history=2, epochs=1, steps_per_epoch=4,
                            val_clips=2, forecast_share=0.0, lr=1e-2, warmup_steps=0, batch_size=1)  # fmt: skip
    calls, poisoned = [0], {2}  # the second training step's loss carries a NaN into its gradient
    real = stage3.DetectionLoss.__call__

    def loss(self, out, *args):
        result = real(self, out, *args)
        calls[0] += 1
        if calls[0] - cfg.val_clips in poisoned:  # the unfused validation comes first
            result["total"] = result["total"] * torch.tensor(float("nan"))
        return result

    monkeypatch.setattr(stage3.DetectionLoss, "__call__", loss)
    summary = stage3.train_fusion(seqs, tmp_path / "f.safetensors", cfg, progress=False, log=None)
    assert summary["history"][0]["skipped"] == 1
    assert all(torch.isfinite(v).all() for v in load_detector(tmp_path / "f.safetensors").state_dict().values())
    calls[0], poisoned = 0, set(range(1, 1000))
    cfg.steps_per_epoch = stage3.MAX_SKIPPED_STEPS + 5
    with pytest.raises(SctmotError, match=r"20 steps in a row had a non-finite loss or gradient .* --resume"):
        stage3.train_fusion(seqs, tmp_path / "g.safetensors", cfg, progress=False, log=None)


def test_validation_sequences_without_a_clip_are_named_right_after_they_are_cached(tmp_path):
    """An empty-gt --val root was refused as "no clip ... to train on", the training data blamed."""
    import shutil

    from sctmot.errors import SctmotError
    from sctmot.models.detector import save_detector
    from sctmot.train.fusion import train_fusion

    simulate_dataset(tmp_path / "train", "mini", seed=3, sequences=1, frames=4)
    shutil.copytree(tmp_path / "train", tmp_path / "val")
    next((tmp_path / "val").glob("*/gt/gt.txt")).write_text("")
    save_detector(Detector(DetectorConfig.preset("nano", input_size=(64, 64))), tmp_path / "d.safetensors")
    cfg = TrainFusionConfig(detector=str(tmp_path / "d.safetensors"), history=2, epochs=1, forecast_share=0.0)
    train, val = discover_sequences(tmp_path / "train"), discover_sequences(tmp_path / "val")
    with pytest.raises(SctmotError, match=r"^no clip of T \+ 1 = 3 frames .* in the validation sequences \(--val\)$"):
        train_fusion(train, tmp_path / "f.safetensors", cfg, val_seqs=val, progress=False, log=None)
