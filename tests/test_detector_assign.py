"""SimOTA assignment and the L_det loss, with tiny targets."""

from __future__ import annotations

import math

import numpy as np
import torch

from sctmot.models.detector.assign import SimOTAAssigner
from sctmot.models.detector.head import HeadOutput
from sctmot.models.detector.loss import DetectionLoss
from sctmot.models.detector.model import Detector, DetectorConfig


def _untrained_outputs(w: int = 320, h: int = 192) -> HeadOutput:
    torch.manual_seed(0)
    with torch.no_grad():
        return Detector(DetectorConfig.preset("nano")).eval()(torch.rand(1, 3, h, w) * 255)


def _one_anchor(box: list[float]) -> HeadOutput:
    """Head output of a single stride-8 anchor at (4, 4) predicting ``box`` (cx, cy, w, h) with zero logits."""
    return HeadOutput(
        torch.tensor([[box]]), torch.zeros(1, 1), torch.zeros(1, 1, 1), torch.tensor([[4.0, 4.0]]), torch.tensor([8.0])
    )


def test_every_tiny_gt_gets_a_positive() -> None:
    out = _untrained_outputs()
    rng = np.random.default_rng(0)
    assigner = SimOTAAssigner()
    for trial in range(20):
        n = 12
        ctr = rng.uniform([8, 8], [312, 184], (n, 2))
        if trial % 2:  # pairs of drones closer than one stride-8 cell
            ctr[1::2] = ctr[::2] + rng.uniform(-3, 3, (n // 2, 2))
        wh = rng.uniform(2.0, 8.0, (n, 2))
        gt = torch.tensor(np.concatenate([ctr, wh], 1), dtype=torch.float32)
        res = assigner.assign(
            out.boxes[0],
            out.obj_logits[0],
            out.cls_logits[0],
            out.centers,
            out.strides,
            gt,
            torch.zeros(n, dtype=torch.long),
        )
        assert set(res.gt_index.tolist()) == set(range(n)), f"trial {trial}: a gt has no positive"
        assert int(res.fg_mask.sum()) == len(res.gt_index)
        # positives sit near their gt (inside the candidate region of 2.5 strides)
        d = (out.centers[res.fg_mask] - gt[res.gt_index, :2]).abs().max(1).values
        assert (d < 2.5 * out.strides[res.fg_mask]).all()


def test_dynamic_k_gives_large_boxes_more_positives() -> None:
    centers = torch.stack(torch.meshgrid(torch.arange(16.0), torch.arange(16.0), indexing="xy"), -1).reshape(-1, 2)
    centers = (centers + 0.5) * 8
    strides = torch.full((256,), 8.0)
    gt = torch.tensor([[64.0, 64.0, 48.0, 48.0], [20.0, 100.0, 4.0, 4.0]])
    # predictions equal to the gt they are nearest to: IoU 1 for the big box's neighbourhood
    near_big = (centers - gt[0, :2]).abs().max(1).values < 24
    pred = torch.where(near_big[:, None], gt[0].expand(256, 4), torch.tensor([0.0, 0.0, 8.0, 8.0]))
    res = SimOTAAssigner().assign(
        pred, torch.zeros(256), torch.zeros(256, 1), centers, strides, gt, torch.zeros(2, dtype=torch.long)
    )
    counts = torch.bincount(res.gt_index, minlength=2)
    assert counts[0] == 10  # k = floor(sum of the top-10 IoUs) = 10
    assert counts[1] >= 1


def test_no_gt_gives_no_positive_and_pure_objectness_loss() -> None:
    out = _untrained_outputs(64, 64)
    parts = DetectionLoss()(out, [torch.zeros(0, 4)], [torch.zeros(0, dtype=torch.long)])
    assert float(parts["reg"]) == 0.0 and float(parts["cls"]) == 0.0
    # every anchor has target 0 at p = 0.01: L_obj = A * -log(0.99) (divided by max(num_fg, 1) = 1)
    a = out.obj_logits.shape[1]
    p = torch.sigmoid(out.obj_logits)
    assert math.isclose(float(parts["obj"]), float(-torch.log(1 - p).sum()), rel_tol=1e-4)
    assert a == 64 + 16 + 4


def test_loss_weights_and_minus_log_iou() -> None:
    # one anchor, prediction = half-overlapping box: IoU 1/3, L_reg = -log(1/3)
    out = _one_anchor([6.0, 4.0, 8.0, 8.0])
    gt = torch.tensor([[2.0, 4.0, 8.0, 8.0]])
    parts = DetectionLoss(reg_weight=5.0)(out, [gt], [torch.zeros(1, dtype=torch.long)])
    assert math.isclose(float(parts["reg"]), -math.log(1 / 3), rel_tol=1e-4)
    bce_obj = -math.log(0.5)  # target 1 at logit 0
    bce_cls = -(1 / 3 * math.log(0.5) + 2 / 3 * math.log(0.5))  # soft target IoU = 1/3 at logit 0
    assert math.isclose(float(parts["obj"]), bce_obj, rel_tol=1e-4)
    assert math.isclose(float(parts["cls"]), bce_cls, rel_tol=1e-4)
    assert math.isclose(float(parts["total"]), 5 * -math.log(1 / 3) + bce_obj + bce_cls, rel_tol=1e-4)


def test_l1_term_is_off_by_default_and_adds_weighted_regression_units() -> None:
    # one positive at stride 8: centre 4 px off (0.5 strides), width 8 vs 4 (log 2), height exact
    out = _one_anchor([6.0, 4.0, 8.0, 4.0])
    gt, cls = [torch.tensor([[2.0, 4.0, 4.0, 4.0]])], [torch.zeros(1, dtype=torch.long)]
    plain = DetectionLoss()(out, gt, cls)
    with_l1 = DetectionLoss(l1_weight=2.0)(out, gt, cls)
    assert float(plain["l1"]) == 0.0
    assert math.isclose(float(with_l1["l1"]), 0.5 + math.log(2.0), rel_tol=1e-5)
    assert math.isclose(float(with_l1["total"]), float(plain["total"]) + 2.0 * float(with_l1["l1"]), rel_tol=1e-5)
