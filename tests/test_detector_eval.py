"""Detector evaluation numbers, data augmentation geometry, and the train/eval/bench CLI verbs."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
import torch

from _detector_helpers import render_dataset
from sctmot.cli import main
from sctmot.eval.detection import (
    FrameResult,
    coco_ap,
    gt_contrast,
    matched_gt,
    nms_survivors,
    size_bin,
    summarize,
)
from sctmot.io.mot import discover_sequences
from sctmot.io.weights import load_weights
from sctmot.models.detector.data import AugmentConfig, FrameIndex, TrainAugment
from sctmot.models.detector.postprocess import Letterbox


def test_coco_ap_hand_computed() -> None:
    gt = np.array([[10, 10, 16, 15.0], [30, 30, 35, 36]])
    assert coco_ap([FrameResult(gt, gt + 0.3, np.array([0.9, 0.8]))])[0] == pytest.approx(1.0)
    # frame 2: a false positive scored above both true positives, and its two gts missed:
    # recall reaches 2/4 at precision 2/3 -> AP = 2/3 * 51/101 (COCO's 101 recall points)
    results = [FrameResult(gt, gt.copy(), np.array([0.9, 0.8])), FrameResult(gt, gt[:1] + 40, np.array([0.95]))]
    ap50, ap = coco_ap(results)
    assert ap50 == pytest.approx(2 / 3 * 51 / 101) and ap == pytest.approx(ap50)
    assert coco_ap([FrameResult(gt, np.zeros((0, 4)), np.zeros(0))]) == (0.0, 0.0)


def test_recall_per_bin_at_thresholds() -> None:
    gt = np.array([[0, 0, 4, 4.0], [20, 20, 30, 30], [50, 50, 90, 90]])  # sizes 4, 10, 40
    boxes = np.array([[0, 0, 4, 4.0], [20, 20, 30, 31], [0, 0, 4.5, 4]])  # third: duplicate of the first
    res = FrameResult(gt, boxes, np.array([0.05, 0.6, 0.7]))
    assert matched_gt(res, 0.1).tolist() == [True, True, False]  # the 0.7 duplicate takes gt 0
    assert matched_gt(res, 0.65).tolist() == [True, False, False]
    rep = summarize([res], {"low": 0.1, "high": 0.65})
    assert rep.counts == {"<8": 1, "8-16": 1, "16-32": 0, ">32": 1, ">=8": 2, "all": 3}
    assert rep.recall["low@0.1"]["<8"] == 1.0 and rep.recall["low@0.1"][">=8"] == 0.5
    assert rep.recall["high@0.65"]["8-16"] == 0.0 and math.isnan(rep.recall["high@0.65"]["16-32"])
    assert size_bin(np.array([7.99, 8.0, 16.0, 32.0, 32.1])).tolist() == [0, 1, 2, 3, 3]


def test_recall_by_contrast_bin() -> None:
    # a grey frame with one dark 6 px UAV (contrast 0.4), one faint 6 px UAV (0.02) and one faint 20 px UAV
    img = np.full((60, 120), 128, np.uint8)
    img[10:16, 10:16] = 26
    img[10:16, 40:46] = 123
    img[30:50, 70:90] = 123
    gt = np.array([[10, 10, 16, 16], [40, 10, 46, 16], [70, 30, 90, 50]], float)
    c = gt_contrast(img, gt)
    np.testing.assert_allclose(c, [0.4, 0.0196, 0.0196], atol=1e-3)
    found = FrameResult(gt, gt[[0, 2]], np.array([0.9, 0.9]), c)  # the faint small one is missed
    rep = summarize([found], {"low": 0.1})
    r = rep.recall["low@0.1"]
    assert r["contrast low"] == 0.5 and r["<8 contrast low"] == 0.0 and r["contrast high"] == 1.0
    assert math.isnan(r["contrast mid"]) and rep.counts["<8 contrast low"] == 1
    assert "contrast low" not in summarize([FrameResult(gt, gt, np.ones(3))], {"low": 0.1}).recall["low@0.1"]


def test_nms_ceiling_counts_gt_that_nms_would_remove() -> None:
    # two 10 px UAVs side by side, 2 px overlap (IoU 0.11 > 0.1) and one alone: a perfect detector keeps 2 of 3
    gt = np.array([[0, 0, 10, 10.0], [8, 0, 18, 10], [40, 40, 50, 50]])
    res = FrameResult(gt, gt.copy(), np.array([0.9, 0.8, 0.7]))
    rep = summarize([res], {"low": 0.1}, nms_iou=0.1)
    assert rep.nms_ceiling[">=8"] == pytest.approx(2 / 3) and rep.recall["low@0.1"][">=8"] == 1.0
    assert summarize([res], {"low": 0.1}, nms_iou=0.2).nms_ceiling["all"] == 1.0  # IoU 0.11 < 0.2: all kept
    assert summarize([res], {"low": 0.1}).nms_ceiling == {} and "nms_ceiling" not in summarize([res], {}).to_dict()
    assert nms_survivors(np.zeros((0, 4)), 0.1, np.random.default_rng(0)).shape == (0,)


def test_letterbox_round_trip() -> None:
    lb = Letterbox.fit((1280, 720), (640, 384))
    assert lb.scale == 0.5 and lb.pad == (0.0, 12.0)
    boxes = np.array([[100.0, 50.0, 140.0, 70.0]])
    assert np.allclose(lb.to_original(lb.to_input(boxes)), boxes)
    assert lb.apply(np.zeros((720, 1280, 3), np.uint8)).shape == (384, 640, 3)


def test_augment_keeps_boxes_on_their_pixels(tmp_path) -> None:
    root = render_dataset(tmp_path / "syn", seqs=1, frames=2, size=(192, 128), n=3, box_range=(10.0, 14.0))
    index = FrameIndex(discover_sequences(root))
    aug = TrainAugment(AugmentConfig(crop=(96, 96), hsv=(0.0, 0.0, 0.0), min_visible=0.99), (192, 128))
    rng = np.random.default_rng(0)
    seen = 0
    for _ in range(20):
        img, boxes = index.load(0)
        crop, cxcywh = aug(img, boxes, rng)
        assert crop.shape == (96, 96, 3) and crop.dtype == np.uint8
        gray = crop.astype(float).mean(-1)
        for cx, cy, w, h in cxcywh:
            assert 0 <= cx - w / 2 and cx + w / 2 <= 96 and 0 <= cy - h / 2 and cy + h / 2 <= 96 and w >= 1
            # drones are dark blobs on a bright sky: their box centre is darker than the crop's median
            assert gray[int(cy), int(cx)] < np.median(gray) - 30
            seen += 1
    assert seen > 10


def test_train_eval_bench_cli(tmp_path) -> None:
    root = render_dataset(tmp_path / "syn", seqs=1, frames=3, size=(128, 96), n=2)
    w = tmp_path / "det.safetensors"
    preset = tmp_path / "p.yaml"
    preset.write_text(
        "model: {depth: 0.33, width: 0.25, depthwise: true, input_size: [128, 96]}\n"
        "train: {batch_size: 2, warmup: 1, augment: {crop: [64, 64]}}\n"
    )
    main(["train", "detector", "--data", str(root), "--preset", str(preset), "--iters", "2", "--out", str(w)])
    stored = load_weights(w)
    assert stored.info["step"] == 2 and stored.config["input_size"] == [128, 96]
    assert stored.info["command"].startswith("sctmot")
    js = tmp_path / "ev.json"
    main(["eval-detector", "--data", str(root), "--weights", str(w), "--json", str(js)])
    rep = json.loads(js.read_text())
    assert rep["frames"] == 3 and rep["num_gt"] == 6 and 0.0 <= rep["AP50"] <= 1.0
    assert set(rep["recall"]) == {"low@0.1", "high@0.5"} and rep["input_size"] == [128, 96]
    main(["eval-detector", "--data", str(root), "--weights", str(w), "--input", "64x64", "--json", str(js)])
    assert json.loads(js.read_text())["input_size"] == [64, 64]  # --input overrides the stored size
    bj = tmp_path / "bench.json"
    main(
        [
            "bench",
            "detector",
            "--weights",
            str(w),
            "--input",
            "160x96",
            "--iters",
            "2",
            "--matmul-size",
            "256",
            "--json",
            str(bj),
        ]
    )
    row = json.loads(bj.read_text())[0]
    assert row["fps"] > 0 and row["gflop_per_frame"] > 0 and row["matmul_gflops"] > 0 and row["input"] == [160, 96]
    assert row["frames"] == "random"
    main(["bench", "detector", "--weights", str(w), "--data", str(root), "--iters", "2", "--matmul-size", "256",
          "--json", str(bj)])  # fmt: skip
    row = json.loads(bj.read_text())[0]
    assert row["frames"] == str(root) and row["fps"] > 0 and row["input"] == [128, 96]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["eval-detector", "--data", "{root}", "--weights", "{root}/none.safetensors"], "no such weights"),
        (["train", "detector", "--data", "{empty}", "--out", "{root}/w.safetensors"], "no MOTChallenge sequence"),
        (["bench", "detector", "--input", "100x64"], "multiples of 32"),
        (["train", "detector", "--data", "{root}", "--preset", "huge", "--out", "{root}/w.safetensors"], "huge"),
    ],
)
def test_cli_errors_are_one_line(tmp_path, capsys, argv, message) -> None:
    root = render_dataset(tmp_path / "syn", seqs=1, frames=1, size=(64, 64), n=1)
    (tmp_path / "empty").mkdir()
    argv = [a.format(root=root, empty=tmp_path / "empty") for a in argv]
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and err.count("\n") == 1


def test_torchrun_ddp_smoke(tmp_path) -> None:
    """Two gloo processes train two steps; rank 0 writes the weights."""
    pytest.importorskip("torch.distributed.run")
    root = render_dataset(tmp_path / "syn", seqs=1, frames=2, size=(64, 64), n=1)
    preset = tmp_path / "p.yaml"
    preset.write_text(
        "model: {depth: 0.33, width: 0.25, depthwise: true, input_size: [64, 64]}\n"
        "train: {batch_size: 1, warmup: 1, augment: {crop: [64, 64]}}\n"
    )
    w = tmp_path / "ddp.safetensors"
    cmd = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--standalone",
        "--nproc_per_node",
        "2",
        "-m",
        "sctmot",
        "train",
        "detector",
        "--data",
        str(root),
        "--preset",
        str(preset),
        "--iters",
        "2",
        "--out",
        str(w),
    ]
    proc = subprocess.run(
        cmd,
        capture_output=True,
        text=True,
        timeout=240,
        env={"OMP_NUM_THREADS": "1", **{k: v for k, v in __import__("os").environ.items() if k != "OMP_NUM_THREADS"}},
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert w.is_file() and load_weights(w).info["step"] == 2
    assert torch.load(w.with_name(w.name + ".ckpt"), weights_only=True)["step"] == 2
