"""Detection loss of paper Sec. III-D (Eq. 22 in the training section):

    L_det = lambda * L_reg + L_obj + L_cls,   L_reg = -log IoU,   lambda = 5.

``L_reg`` is averaged over SimOTA positives, ``L_obj`` (BCE, target 1 on positives and 0
elsewhere) is summed over all anchors and divided by the number of positives, as in YOLOX;
``L_cls`` is BCE on positives with the IoU-aware soft target ``IoU(pred, gt)`` for the gt class.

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
    """

    def __init__(self, reg_weight: float = 5.0, assigner: SimOTAAssigner | None = None) -> None:
        self.reg_weight = reg_weight
        self.assigner = assigner or SimOTAAssigner()

    def __call__(
        self, out: HeadOutput, gt_boxes: list[torch.Tensor], gt_classes: list[torch.Tensor]
    ) -> dict[str, torch.Tensor]:
        """``gt_boxes[b]``: ``(G_b, 4)`` cx,cy,w,h in input pixels; returns ``total, reg, obj, cls, num_fg``."""
        obj_t = torch.zeros_like(out.obj_logits)  # (B,A)
        fg_boxes, fg_targets, fg_cls_t, fg_cls_logits = [], [], [], []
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
            fg_cls_logits.append(out.cls_logits[b, res.fg_mask])
            fg_cls_t.append(F.one_hot(gtc[res.gt_index], num_classes).float() * res.ious[:, None].clamp(min=0.0))
        num_fg = max(sum(len(t) for t in fg_targets), 1)
        loss_obj = F.binary_cross_entropy_with_logits(out.obj_logits.float(), obj_t, reduction="sum") / num_fg
        if fg_targets:
            iou = iou_cxcywh(torch.cat(fg_boxes).float(), torch.cat(fg_targets).float())
            loss_reg = -torch.log(iou.clamp(min=1e-6)).sum() / num_fg
            loss_cls = (
                F.binary_cross_entropy_with_logits(
                    torch.cat(fg_cls_logits).float(), torch.cat(fg_cls_t), reduction="sum"
                )
                / num_fg
            )
        else:
            zero = out.boxes.sum() * 0.0
            loss_reg, loss_cls = zero, zero
        total = self.reg_weight * loss_reg + loss_obj + loss_cls
        return {
            "total": total,
            "reg": loss_reg.detach(),
            "obj": loss_obj.detach(),
            "cls": loss_cls.detach(),
            "num_fg": torch.tensor(float(num_fg)),
        }
