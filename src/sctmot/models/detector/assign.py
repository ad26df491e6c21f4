"""SimOTA label assignment (YOLOX, Ge et al. 2021), adapted to targets a few pixels wide.

For each image: candidate anchors are those whose cell centre lies inside a gt box or within
``center_radius * stride`` of its centre. The cost of pairing gt ``g`` with anchor ``a`` is
``L_cls(g, a) + 3 * (-log IoU(g, a)) + 1e5 * [a outside box-and-centre region of g]``; each gt
takes its ``k_g`` cheapest anchors with ``k_g = max(1, floor(sum of its top-10 IoUs))``; an
anchor claimed by several gts goes to the cheapest.

Tiny-target changes (documented deviation): the geometric regions use the gt box grown to at
least ``min_box`` pixels, and any gt left without a positive after conflict resolution takes its
cheapest still-unassigned candidate. So every gt whose neighbourhood has a free anchor gets at
least one positive, even a 3-pixel drone between two stride-8 cell centres.

Example:
    >>> import torch
    >>> a = SimOTAAssigner()
    >>> centers = torch.tensor([[4., 4.], [12., 4.], [4., 12.], [12., 12.]])
    >>> strides = torch.full((4,), 8.)
    >>> pred = torch.tensor([[10., 5., 4., 4.]]).repeat(4, 1)
    >>> res = a.assign(pred, torch.zeros(4), torch.zeros(4, 1), centers, strides,
    ...                torch.tensor([[10., 5., 3., 3.]]), torch.zeros(1, dtype=torch.long))
    >>> int(res.fg_mask.sum()) >= 1
    True
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from sctmot.models.detector.boxes import iou_cxcywh


@dataclass
class Assignment:
    """Result for one image with ``A`` anchors.

    Attributes:
        fg_mask: ``(A,)`` bool, positive anchors.
        gt_index: ``(F,)`` the gt index of each positive (in anchor order).
        ious: ``(F,)`` IoU of each positive's prediction with its gt (the class target's soft label).
    """

    fg_mask: torch.Tensor
    gt_index: torch.Tensor
    ious: torch.Tensor


class SimOTAAssigner:
    """Dynamic-k optimal-transport-style assignment.

    Args:
        center_radius: candidate radius around the gt centre, in strides.
        topk: how many top IoUs set the dynamic k.
        iou_weight: weight of ``-log IoU`` in the cost.
        min_box: the geometric regions use gt boxes of at least this size (px).
    """

    def __init__(self, center_radius: float = 2.5, topk: int = 10, iou_weight: float = 3.0, min_box: float = 8.0):
        self.center_radius = center_radius
        self.topk = topk
        self.iou_weight = iou_weight
        self.min_box = min_box

    @torch.no_grad()
    def assign(
        self,
        pred_boxes: torch.Tensor,
        obj_logits: torch.Tensor,
        cls_logits: torch.Tensor,
        centers: torch.Tensor,
        strides: torch.Tensor,
        gt_boxes: torch.Tensor,
        gt_classes: torch.Tensor,
    ) -> Assignment:
        """Assign ``G`` gts (``gt_boxes (G,4)`` cx,cy,w,h px) to ``A`` anchors of one image."""
        num_anchors = centers.shape[0]
        device = centers.device
        if gt_boxes.shape[0] == 0:
            return Assignment(
                torch.zeros(num_anchors, dtype=torch.bool, device=device),
                torch.zeros(0, dtype=torch.long, device=device),
                torch.zeros(0, device=device),
            )
        in_box, in_ctr = self._geometry(centers, strides, gt_boxes)  # (G,A) each
        cand = (in_box | in_ctr).any(0)  # (A,)
        cand_idx = cand.nonzero().squeeze(1)  # (Ac,)
        in_both = (in_box & in_ctr)[:, cand_idx]  # (G,Ac)

        boxes = pred_boxes[cand_idx].float()
        ious = iou_cxcywh(gt_boxes.float(), boxes, pairwise=True)  # (G,Ac)
        probs = (cls_logits[cand_idx].float().sigmoid() * obj_logits[cand_idx, None].float().sigmoid()).sqrt()
        onehot = F.one_hot(gt_classes, cls_logits.shape[-1]).float()  # (G,C)
        p = probs[None].expand(gt_boxes.shape[0], -1, -1).clamp(1e-6, 1 - 1e-6)  # (G,Ac,C)
        cls_cost = F.binary_cross_entropy(p, onehot[:, None].expand_as(p), reduction="none").sum(-1)
        cost = cls_cost + self.iou_weight * -torch.log(ious + 1e-8) + 1e5 * (~in_both).float()
        cost = cost + 1e7 * (~(in_box | in_ctr)[:, cand_idx]).float()  # never outside the gt's own region

        matching = self._dynamic_k(cost, ious, (in_box | in_ctr)[:, cand_idx])  # (G,Ac) bool
        fg_c = matching.any(0)
        gt_of = cost.masked_fill(~matching, float("inf")).argmin(0)  # (Ac,) cheapest claimant
        fg_mask = torch.zeros(num_anchors, dtype=torch.bool, device=device)
        fg_mask[cand_idx[fg_c]] = True
        gt_index_full = torch.full((num_anchors,), -1, dtype=torch.long, device=device)
        gt_index_full[cand_idx[fg_c]] = gt_of[fg_c]
        iou_full = torch.zeros(num_anchors, device=device)
        iou_full[cand_idx] = ious.gather(0, gt_of[None]).squeeze(0)
        gt_index = gt_index_full[fg_mask]
        return Assignment(fg_mask, gt_index, iou_full[fg_mask])

    def _geometry(
        self, centers: torch.Tensor, strides: torch.Tensor, gt: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        ctr = centers[None]  # (1,A,2)
        half = gt[:, None, 2:].clamp(min=self.min_box) / 2  # (G,1,2)
        d = (ctr - gt[:, None, :2]).abs()  # (G,A,2)
        in_box = (d < half).all(-1)
        in_ctr = (d < self.center_radius * strides[None, :, None]).all(-1)
        return in_box, in_ctr

    def _dynamic_k(self, cost: torch.Tensor, ious: torch.Tensor, allowed: torch.Tensor) -> torch.Tensor:
        g, ac = cost.shape
        k_iou = min(self.topk, ac)
        dyn_k = ious.topk(k_iou, dim=1).values.sum(1).int().clamp(min=1)  # (G,)
        matching = torch.zeros_like(cost, dtype=torch.bool)
        order = cost.argsort(dim=1)  # (G,Ac)
        ranks = torch.arange(ac, device=cost.device)[None].expand(g, -1)
        take = ranks < dyn_k[:, None]
        matching.scatter_(1, order, take)
        matching &= allowed
        # conflicts: an anchor claimed by several gts keeps only the cheapest claim
        multi = matching.sum(0) > 1
        if multi.any():
            best = cost[:, multi].argmin(0)
            matching[:, multi] = False
            matching[best, multi.nonzero().squeeze(1)] = True
        # tiny-target guarantee: a gt left empty takes its cheapest free, allowed anchor
        for gi in (~matching.any(1)).nonzero().squeeze(1).tolist():
            free = allowed[gi] & ~matching.any(0)
            if free.any():
                j = cost[gi].masked_fill(~free, float("inf")).argmin()
                matching[gi, j] = True
        return matching
