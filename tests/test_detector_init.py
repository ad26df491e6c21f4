"""`sctmot train detector --init`: fine-tuning starts from earlier weights of the same architecture."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from sctmot.errors import SctmotError
from sctmot.models.detector import Detector, DetectorConfig, save_detector
from sctmot.train.detector import _load_init


def test_init_copies_weights_and_rejects_other_architectures(tmp_path: Path) -> None:
    torch.manual_seed(0)
    src = Detector(DetectorConfig.preset("nano", input_size=(128, 128)))
    p = tmp_path / "src.safetensors"
    save_detector(src, p)

    torch.manual_seed(1)
    dst = Detector(DetectorConfig.preset("nano", input_size=(128, 128)))
    key = next(iter(src.state_dict()))
    assert not torch.equal(dst.state_dict()[key], src.state_dict()[key])
    _load_init(dst, p)
    for k, v in src.state_dict().items():
        assert torch.equal(dst.state_dict()[k], v), k

    with pytest.raises(SctmotError, match="another architecture"):
        _load_init(Detector(DetectorConfig.preset("tiny", input_size=(128, 128))), p)


def test_init_ignores_inference_only_settings(tmp_path: Path) -> None:
    """Weights stored with another input size or thresholds (the bundled detector runs at 704x416) fine-tune
    into the preset's training input."""
    src = Detector(DetectorConfig.preset("nano", input_size=(160, 96), nms_iou=0.3))
    p = tmp_path / "src.safetensors"
    save_detector(src, p)
    dst = Detector(DetectorConfig.preset("nano", input_size=(128, 128)))
    _load_init(dst, p)
    assert dst.cfg.input_size == (128, 128)
    for k, v in src.state_dict().items():
        assert torch.equal(dst.state_dict()[k], v), k


def test_init_from_the_bundled_detector() -> None:
    _load_init(Detector(DetectorConfig.preset("nano")), "detector-nano-synthswarm")
