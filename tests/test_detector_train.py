"""Detector training: a few hundred steps on the SynthSwarm ``mini`` preset lift AP50 far above an untrained model."""

from __future__ import annotations

import pytest
import torch

from sctmot.eval.detection import run_detector, summarize
from sctmot.io.mot import discover_sequences
from sctmot.models.detector.data import AugmentConfig
from sctmot.models.detector.model import Detector, DetectorConfig
from sctmot.models.detector.weights import load_detector
from sctmot.train.detector import DetectorPreset, TrainConfig, train_detector


@pytest.fixture(scope="module")
def mini(tmp_path_factory):
    from sctmot.sim import simulate_dataset

    root = tmp_path_factory.mktemp("mini")
    simulate_dataset(root, preset="mini", seed=0)
    return discover_sequences(root)


def _preset(iters: int) -> DetectorPreset:
    return DetectorPreset(
        model=DetectorConfig.preset("nano", input_size=(320, 192)),
        train=TrainConfig(
            iters=iters,
            batch_size=4,
            optimizer="adamw",
            lr=0.004,
            warmup=20,
            ema_tau=50,
            augment=AugmentConfig(crop=(96, 96)),
            threads=1,
        ),
    )


def test_training_raises_ap50(mini, tmp_path) -> None:
    torch.manual_seed(0)
    th = {"low": 0.1}
    untrained = summarize(run_detector(Detector(_preset(1).model), mini, progress=False, max_frames=30), th)
    out = tmp_path / "det.safetensors"
    logs = train_detector(_preset(200), mini, out, progress=False)
    assert (tmp_path / "det.safetensors.ckpt").is_file() and logs["num_fg"] >= 1
    trained = summarize(run_detector(load_detector(out), mini, progress=False, max_frames=30), th)
    assert untrained.ap50 < 0.02
    assert trained.ap50 > 0.3, trained.to_dict()
    assert trained.recall["low@0.1"]["all"] > 0.3


def test_resume_continues_from_checkpoint(mini, tmp_path) -> None:
    out = tmp_path / "det.safetensors"
    train_detector(_preset(2), mini, out, progress=False)
    state = torch.load(tmp_path / "det.safetensors.ckpt", weights_only=True)
    assert state["step"] == 2
    train_detector(_preset(3), mini, out, resume=True, progress=False)  # one more step
    assert torch.load(tmp_path / "det.safetensors.ckpt", weights_only=True)["step"] == 3
    assert load_detector(out).cfg.input_size == (320, 192)
