"""CSPDarknet backbone (YOLOX): a Focus stem and four stride-2 stages with CSP blocks.

Example:
    >>> import torch
    >>> feats = CSPDarknet(depth=0.33, width=0.25)(torch.zeros(1, 3, 64, 64))
    >>> [tuple(f.shape[1:]) for f in feats]
    [(64, 8, 8), (128, 4, 4), (256, 2, 2)]
"""

from __future__ import annotations

import torch
from torch import nn

from sctmot.models.detector.blocks import CSPLayer, Focus, SPPBottleneck, conv3


class CSPDarknet(nn.Module):
    """Returns the stride-8, 16 and 32 maps ("dark3/4/5") with ``256/512/1024 * width`` channels."""

    def __init__(self, depth: float = 0.33, width: float = 0.375, depthwise: bool = False) -> None:
        super().__init__()
        c = int(width * 64)
        n = max(round(depth * 3), 1)
        self.stem = Focus(3, c, 3)  # stride 2

        def stage(cin: int, cout: int, blocks: int, last: bool = False) -> nn.Sequential:
            layers: list[nn.Module] = [conv3(cin, cout, 2, depthwise)]
            if last:
                layers.append(SPPBottleneck(cout, cout))
            layers.append(CSPLayer(cout, cout, blocks, shortcut=not last, depthwise=depthwise))
            return nn.Sequential(*layers)

        self.dark2 = stage(c, 2 * c, n)  # stride 4
        self.dark3 = stage(2 * c, 4 * c, 3 * n)  # stride 8
        self.dark4 = stage(4 * c, 8 * c, 3 * n)  # stride 16
        self.dark5 = stage(8 * c, 16 * c, n, last=True)  # stride 32
        self.out_channels = (4 * c, 8 * c, 16 * c)

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        x = self.dark2(self.stem(x))
        c3 = self.dark3(x)
        c4 = self.dark4(c3)
        c5 = self.dark5(c4)
        return [c3, c4, c5]
