"""Convolution blocks of YOLOX's CSPDarknet/PAFPN (Ge et al., 2021), written from the paper's description.

Example:
    >>> import torch
    >>> CSPLayer(16, 32, n=1)(torch.zeros(1, 16, 8, 8)).shape
    torch.Size([1, 32, 8, 8])
"""

from __future__ import annotations

import torch
from torch import nn


class BaseConv(nn.Module):
    """Conv2d -> BatchNorm -> SiLU, 'same' padding."""

    def __init__(self, cin: int, cout: int, k: int = 1, stride: int = 1, groups: int = 1) -> None:
        super().__init__()
        self.conv = nn.Conv2d(cin, cout, k, stride, (k - 1) // 2, groups=groups, bias=False)
        self.bn = nn.BatchNorm2d(cout, eps=1e-3, momentum=0.03)
        self.act = nn.SiLU(inplace=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.act(self.bn(self.conv(x)))

    @torch.no_grad()
    def fuse_bn(self) -> None:
        """Fold the (eval-mode) BatchNorm into the conv: ``w' = w g / sigma``, ``b' = beta - mu g / sigma``."""
        if isinstance(self.bn, nn.Identity):
            return
        std = (self.bn.running_var + self.bn.eps).sqrt()
        g = self.bn.weight / std
        fused = nn.Conv2d(
            self.conv.in_channels,
            self.conv.out_channels,
            self.conv.kernel_size,
            self.conv.stride,
            self.conv.padding,
            groups=self.conv.groups,
            bias=True,
        ).to(self.conv.weight)
        fused.weight.copy_(self.conv.weight * g[:, None, None, None])
        fused.bias.copy_(self.bn.bias - self.bn.running_mean * g)
        self.conv, self.bn = fused, nn.Identity()


class DWConv(nn.Module):
    """Depthwise ``k x k`` conv followed by a pointwise conv (the ``nano`` preset's building block)."""

    def __init__(self, cin: int, cout: int, k: int = 3, stride: int = 1) -> None:
        super().__init__()
        self.dconv = BaseConv(cin, cin, k, stride, groups=cin)
        self.pconv = BaseConv(cin, cout, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.pconv(self.dconv(x))


def conv3(cin: int, cout: int, stride: int = 1, depthwise: bool = False) -> nn.Module:
    """A 3x3 conv block, depthwise-separable when ``depthwise``."""
    return DWConv(cin, cout, 3, stride) if depthwise else BaseConv(cin, cout, 3, stride)


class Bottleneck(nn.Module):
    """1x1 -> 3x3 with an optional residual."""

    def __init__(self, cin: int, cout: int, shortcut: bool = True, depthwise: bool = False) -> None:
        super().__init__()
        self.conv1 = BaseConv(cin, cout, 1)
        self.conv2 = conv3(cout, cout, 1, depthwise)
        self.use_add = shortcut and cin == cout

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.conv2(self.conv1(x))
        return x + y if self.use_add else y


class CSPLayer(nn.Module):
    """Cross-stage-partial block: two 1x1 branches, ``n`` bottlenecks on one, concat, 1x1."""

    def __init__(self, cin: int, cout: int, n: int = 1, shortcut: bool = True, depthwise: bool = False) -> None:
        super().__init__()
        hidden = cout // 2
        self.conv1 = BaseConv(cin, hidden, 1)
        self.conv2 = BaseConv(cin, hidden, 1)
        self.conv3 = BaseConv(2 * hidden, cout, 1)
        self.m = nn.Sequential(*[Bottleneck(hidden, hidden, shortcut, depthwise) for _ in range(n)])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.conv3(torch.cat([self.m(self.conv1(x)), self.conv2(x)], dim=1))


class SPPBottleneck(nn.Module):
    """Spatial pyramid pooling (max-pools 5/9/13) between two 1x1 convs."""

    def __init__(self, cin: int, cout: int, kernels: tuple[int, ...] = (5, 9, 13)) -> None:
        super().__init__()
        hidden = cin // 2
        self.conv1 = BaseConv(cin, hidden, 1)
        self.pools = nn.ModuleList(nn.MaxPool2d(k, 1, k // 2) for k in kernels)
        self.conv2 = BaseConv(hidden * (len(kernels) + 1), cout, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.conv1(x)
        return self.conv2(torch.cat([x] + [p(x) for p in self.pools], dim=1))


class Focus(nn.Module):
    """Space-to-depth (2x2 pixels -> 4 channels) then a conv: the stem, stride 2."""

    def __init__(self, cin: int, cout: int, k: int = 3) -> None:
        super().__init__()
        self.conv = BaseConv(cin * 4, cout, k)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        # (B,C,H,W) -> (B,4C,H/2,W/2)
        x = torch.cat([x[..., ::2, ::2], x[..., 1::2, ::2], x[..., ::2, 1::2], x[..., 1::2, 1::2]], dim=1)
        return self.conv(x)
