"""YOLOX decoupled head: per level a 1x1 stem, then separate classification and regression branches.

The head decodes anchor-free boxes on each level's grid: for cell ``(i, j)`` at stride ``s``
the centre is ``((j + 0.5 + dx) s, (i + 0.5 + dy) s)`` and the size ``(exp(dw) s, exp(dh) s)``.

Example:
    >>> import torch
    >>> head = DecoupledHead(num_classes=1, in_channels=(16, 32, 64), width=0.25)
    >>> out = head([torch.zeros(2, 16, 8, 8), torch.zeros(2, 32, 4, 4), torch.zeros(2, 64, 2, 2)], (8, 16, 32))
    >>> tuple(out.boxes.shape), tuple(out.obj_logits.shape), tuple(out.centers.shape)
    ((2, 84, 4), (2, 84), (84, 2))
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn

from sctmot.models.detector.blocks import BaseConv, conv3

_MAX_LOG_WH = 8.0  # exp clamp: boxes at most e^8 strides wide


@dataclass
class HeadOutput:
    """Flattened predictions over all levels, ``A = sum_l H_l W_l`` anchors.

    Attributes:
        boxes: ``(B, A, 4)`` decoded ``cx, cy, w, h`` in input pixels.
        obj_logits: ``(B, A)`` objectness logits.
        cls_logits: ``(B, A, C)`` class logits.
        centers: ``(A, 2)`` anchor (cell-centre) coordinates in input pixels.
        strides: ``(A,)`` the stride of each anchor's level.
    """

    boxes: torch.Tensor
    obj_logits: torch.Tensor
    cls_logits: torch.Tensor
    centers: torch.Tensor
    strides: torch.Tensor

    def scores(self) -> torch.Tensor:
        """``(B, A)`` detection confidence ``sigmoid(obj) * max_c sigmoid(cls_c)``."""
        return self.obj_logits.sigmoid() * self.cls_logits.sigmoid().amax(-1)


class DecoupledHead(nn.Module):
    """Decoupled head with ``256 * width`` hidden channels, shared design across the three levels."""

    def __init__(
        self, num_classes: int, in_channels: tuple[int, ...], width: float, depthwise: bool = False, prior: float = 0.01
    ) -> None:
        super().__init__()
        hidden = int(256 * width)
        self.num_classes = num_classes
        self.stems = nn.ModuleList(BaseConv(c, hidden, 1) for c in in_channels)

        def branch() -> nn.Sequential:
            return nn.Sequential(conv3(hidden, hidden, 1, depthwise), conv3(hidden, hidden, 1, depthwise))

        self.cls_convs = nn.ModuleList(branch() for _ in in_channels)
        self.reg_convs = nn.ModuleList(branch() for _ in in_channels)
        self.cls_preds = nn.ModuleList(nn.Conv2d(hidden, num_classes, 1) for _ in in_channels)
        self.reg_preds = nn.ModuleList(nn.Conv2d(hidden, 4, 1) for _ in in_channels)
        self.obj_preds = nn.ModuleList(nn.Conv2d(hidden, 1, 1) for _ in in_channels)
        bias = -math.log((1 - prior) / prior)  # start at p = prior: stable focal-free BCE on sparse targets
        for conv in [*self.cls_preds, *self.obj_preds]:
            nn.init.constant_(conv.bias, bias)

    def forward(self, feats: list[torch.Tensor], strides: tuple[int, ...]) -> HeadOutput:
        boxes, objs, clss, centers, stride_list = [], [], [], [], []
        for level, (x, s) in enumerate(zip(feats, strides, strict=True)):
            x = self.stems[level](x)
            cls = self.cls_preds[level](self.cls_convs[level](x))  # (B,C,H,W)
            reg_feat = self.reg_convs[level](x)
            reg = self.reg_preds[level](reg_feat)  # (B,4,H,W)
            obj = self.obj_preds[level](reg_feat)  # (B,1,H,W)
            b, _, h, w = reg.shape
            ys, xs = torch.meshgrid(
                torch.arange(h, device=x.device, dtype=reg.dtype),
                torch.arange(w, device=x.device, dtype=reg.dtype),
                indexing="ij",
            )
            ctr = (torch.stack([xs, ys], -1).reshape(-1, 2) + 0.5) * s  # (HW,2)
            reg = reg.flatten(2).transpose(1, 2)  # (B,HW,4)
            xy = ctr + reg[..., :2] * s
            wh = reg[..., 2:].clamp(max=_MAX_LOG_WH).exp() * s
            boxes.append(torch.cat([xy, wh], -1))
            objs.append(obj.flatten(1))  # (B,HW)
            clss.append(cls.flatten(2).transpose(1, 2))  # (B,HW,C)
            centers.append(ctr)
            stride_list.append(torch.full((h * w,), float(s), device=x.device, dtype=reg.dtype))
        return HeadOutput(
            boxes=torch.cat(boxes, 1),
            obj_logits=torch.cat(objs, 1),
            cls_logits=torch.cat(clss, 1),
            centers=torch.cat(centers, 0),
            strides=torch.cat(stride_list, 0),
        )
