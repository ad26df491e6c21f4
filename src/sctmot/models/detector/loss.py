"""Detection loss of paper Sec. III-D (Eq. 22 in the training section):

    L_det = lambda * L_reg + L_obj + L_cls,   L_reg = -log IoU,   lambda = 5.

``L_reg`` is averaged over SimOTA positives, ``L_obj`` (BCE, target 1 on positives and 0
elsewhere) is summed over all anchors and divided by the number of positives, as in YOLOX;
``L_cls`` is BCE on positives with the IoU-aware soft target ``IoU(pred, gt)`` for the gt class.

Optional ``L_l1`` (``l1_weight`` > 0, off by default: the paper's loss has no such term): YOLOX's extra L1 loss
for its last epochs, on the box in the head's own regression units, ``|dcx| / stride + |dcy| / stride +
|log(w / w_gt)| + |log(h / h_gt)|`` summed over positives and divided by their number. Unlike ``-log IoU``,
whose gradient fades as a box nears its target, it keeps pulling centres and sizes of few-pixel boxes to the
exact gt, which is what the IoU >= 0.5 match of a tiny UAV needs.

Example:
    >>> import torch
    >>> from sctmot.models.detector.head import HeadOutput
    >>> out = HeadOutput(torch.tensor([[[4., 4., 8., 8.]]]), torch.zeros(1, 1), torch.zeros(1, 1, 1),
    ...                  torch.tensor([[4., 4.]]), torch.tensor([8.]))
    >>> parts = DetectionLoss()(out, [torch.tensor([[4., 4., 8., 8.]])], [torch.tensor([0])])
    >>> abs(round(float(parts["reg"]), 4))
    0.0
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from sctmot.models.detector.assign import SimOTAAssigner
from sctmot.models.detector.boxes import iou_cxcywh
from sctmot.models.detector.head import HeadOutput


class DetectionLoss:
    """Computes the three loss terms and their weighted total.

    Args:
        reg_weight: lambda of the paper (5).
        assigner: label assignment; SimOTA with tiny-target settings by default.
        l1_weight: weight of the optional L1 term (0 = the paper's loss).
    """

    def __init__(self, reg_weight: float = 5.0, assigner: SimOTAAssigner | None = None, l1_weight: float = 0.0) -> None:
        self.reg_weight = reg_weight
        self.assigner = assigner or SimOTAAssigner()
        self.l1_weight = l1_weight

    def __call__(
        self, out: HeadOutput, gt_boxes: list[torch.Tensor], gt_classes: list[torch.Tensor]
    ) -> dict[str, torch.Tensor]:
        """``gt_boxes[b]``: ``(G_b, 4)`` cx,cy,w,h in input pixels; returns ``total, reg, obj, cls, l1, num_fg``."""
        obj_t = torch.zeros_like(out.obj_logits)  # (B,A)
        fg_boxes, fg_targets, fg_strides, fg_cls_t, fg_cls_logits = [], [], [], [], []
        num_classes = out.cls_logits.shape[-1]
        for b, (gtb, gtc) in enumerate(zip(gt_boxes, gt_classes, strict=True)):
            res = self.assigner.assign(
                out.boxes[b].detach(),
                out.obj_logits[b].detach(),
                out.cls_logits[b].detach(),
                out.centers,
                out.strides,
                gtb,
                gtc,
            )
            if not res.fg_mask.any():
                continue
            obj_t[b, res.fg_mask] = 1.0
            fg_boxes.append(out.boxes[b, res.fg_mask])
            fg_targets.append(gtb[res.gt_index])
            fg_strides.append(out.strides[res.fg_mask])
            fg_cls_logits.append(out.cls_logits[b, res.fg_mask])
            fg_cls_t.append(F.one_hot(gtc[res.gt_index], num_classes).float() * res.ious[:, None].clamp(min=0.0))
        num_fg = max(sum(len(t) for t in fg_targets), 1)
        loss_obj = F.binary_cross_entropy_with_logits(out.obj_logits.float(), obj_t, reduction="sum") / num_fg
        zero = out.boxes.sum() * 0.0
        loss_l1 = zero
        if fg_targets:
            pb, tb = torch.cat(fg_boxes).float(), torch.cat(fg_targets).float()  # (F, 4) cx,cy,w,h
            iou = iou_cxcywh(pb, tb)
            loss_reg = -torch.log(iou.clamp(min=1e-6)).sum() / num_fg
            if self.l1_weight > 0:
                loss_l1 = l1_regression(pb, tb, torch.cat(fg_strides).float()) / num_fg
            loss_cls = (
                F.binary_cross_entropy_with_logits(
                    torch.cat(fg_cls_logits).float(), torch.cat(fg_cls_t), reduction="sum"
                )
                / num_fg
            )
        else:
            loss_reg, loss_cls = zero, zero
        total = self.reg_weight * loss_reg + loss_obj + loss_cls + self.l1_weight * loss_l1
        return {
            "total": total,
            "reg": loss_reg.detach(),
            "obj": loss_obj.detach(),
            "cls": loss_cls.detach(),
            "l1": loss_l1.detach(),
            "num_fg": torch.tensor(float(num_fg)),
        }


def l1_regression(pred: torch.Tensor, target: torch.Tensor, strides: torch.Tensor) -> torch.Tensor:
    """Summed L1 distance in regression units: centre offsets in strides, sizes as log ratios.

    Args:
        pred, target: ``(F, 4)`` cx, cy, w, h in input pixels.
        strides: ``(F,)`` the stride of each positive's anchor.

    Example:
        >>> import torch
        >>> t = torch.tensor([[10., 10., 4., 4.]])
        >>> round(float(l1_regression(torch.tensor([[12., 10., 8., 4.]]), t, torch.tensor([8.]))), 4)
        0.9431
    """
    centre = (pred[:, :2] - target[:, :2]).abs().sum(-1) / strides  # (F,)
    size = (torch.log(pred[:, 2:].clamp(min=1e-3)) - torch.log(target[:, 2:].clamp(min=1e-3))).abs().sum(-1)
    return (centre + size).sum()
