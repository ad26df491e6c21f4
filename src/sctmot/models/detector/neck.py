"""PAFPN neck (YOLOX): top-down FPN then bottom-up PAN over the stride-8/16/32 maps.

Example:
    >>> import torch
    >>> neck = PAFPN(depth=0.33, in_channels=(64, 128, 256))
    >>> outs = neck([torch.zeros(1, 64, 8, 8), torch.zeros(1, 128, 4, 4), torch.zeros(1, 256, 2, 2)])
    >>> [tuple(o.shape[1:]) for o in outs]
    [(64, 8, 8), (128, 4, 4), (256, 2, 2)]
"""

from __future__ import annotations

import torch
from torch import nn

from sctmot.models.detector.blocks import BaseConv, CSPLayer, conv3


class PAFPN(nn.Module):
    """Keeps each level's channel count, so a fusion module between neck and head sees backbone shapes."""

    def __init__(self, depth: float, in_channels: tuple[int, int, int], depthwise: bool = False) -> None:
        super().__init__()
        c3, c4, c5 = in_channels
        n = max(round(3 * depth), 1)
        self.up = nn.Upsample(scale_factor=2, mode="nearest")
        self.lateral5 = BaseConv(c5, c4, 1)
        self.td4 = CSPLayer(2 * c4, c4, n, False, depthwise)
        self.reduce4 = BaseConv(c4, c3, 1)
        self.td3 = CSPLayer(2 * c3, c3, n, False, depthwise)
        self.down3 = conv3(c3, c3, 2, depthwise)
        self.bu4 = CSPLayer(2 * c3, c4, n, False, depthwise)
        self.down4 = conv3(c4, c4, 2, depthwise)
        self.bu5 = CSPLayer(2 * c4, c5, n, False, depthwise)

    def forward(self, feats: list[torch.Tensor]) -> list[torch.Tensor]:
        x3, x4, x5 = feats
        p5 = self.lateral5(x5)  # (B,c4,H/32,W/32)
        f4 = self.td4(torch.cat([self.up(p5), x4], 1))
        p4 = self.reduce4(f4)  # (B,c3,H/16,W/16)
        out3 = self.td3(torch.cat([self.up(p4), x3], 1))  # (B,c3,H/8,W/8)
        out4 = self.bu4(torch.cat([self.down3(out3), p4], 1))  # (B,c4,H/16,W/16)
        out5 = self.bu5(torch.cat([self.down4(out4), p5], 1))  # (B,c5,H/32,W/32)
        return [out3, out4, out5]
