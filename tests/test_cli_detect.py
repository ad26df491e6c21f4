"""`sctmot detect`: detector output written as MOT det files that `sctmot track` reads."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sctmot.io import MotTable, read_det
from sctmot.io.frames import MotSequenceSource


@pytest.fixture(scope="module")
def mini(tmp_path_factory) -> Path:
    from sctmot.sim import simulate_dataset

    root = tmp_path_factory.mktemp("mini")
    simulate_dataset(root, preset="mini", seed=3, sequences=1, frames=3)
    return root


@pytest.fixture(scope="module")
def weights(tmp_path_factory) -> Path:
    import torch

    from sctmot.models.detector import Detector, DetectorConfig, save_detector

    torch.manual_seed(0)
    model = Detector(DetectorConfig.preset("nano", input_size=(320, 192)))
    with torch.no_grad():  # an untrained net scores ~1e-4 everywhere; lift it so there is output to compare
        for conv in [*model.head.obj_preds, *model.head.cls_preds]:
            conv.weight.mul_(20.0)
            conv.bias.fill_(1.0)
    p = tmp_path_factory.mktemp("w") / "det.safetensors"
    save_detector(model, p)
    return p


def test_detect_writes_what_the_detector_returns(mini: Path, weights: Path, tmp_path: Path) -> None:
    from sctmot.cli import main
    from sctmot.models.detector import load_detector

    main(["detect", "--seqs", str(mini), "--out", str(tmp_path), "--weights", str(weights), "--min-score", "0.0"])
    seq = next(p for p in mini.iterdir() if (p / "seqinfo.ini").is_file())
    det = read_det(tmp_path / f"{seq.name}.txt")
    model = load_detector(weights).fuse_for_inference()
    frame, img = next(iter(MotSequenceSource(seq)))
    ref = model.detect([img])[0]
    rows = det.at_frame(frame)
    assert len(rows) == len(ref) > 0
    order = np.argsort(-rows.score)
    np.testing.assert_allclose(rows.xyxy[order], ref.boxes.numpy(), atol=0.02)
    np.testing.assert_allclose(rows.score[order], ref.scores.numpy(), atol=1e-4)
    assert set(det.ids.tolist()) <= {-1}


def test_detect_on_sequences_without_images_is_one_line_error(tmp_path: Path, write_mot_seq) -> None:
    seq = write_mot_seq(MotTable.from_arrays([1], [1], [[10, 10, 5, 5]]), seq_length=3)
    r = subprocess.run(
        [sys.executable, "-m", "sctmot", "detect", "--seqs", str(seq.parent), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert r.stderr.strip().count("\n") == 0 and "image folder" in r.stderr
