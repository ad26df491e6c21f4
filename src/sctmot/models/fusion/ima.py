"""IMA: the interactively motion-assisted fusion of IMANet, the paper's baseline fusion (Sec. IV, Fig. 7, Tables 5-7).

What IMANet ("An Interactively Motion-Assisted Network for Multiple Object Tracking in Complex Traffic Scenes")
specifies, as far as its abstract goes (the full text was not available here): an object motion model that
accounts for the camera's movement supplies where each tracked object will be, and a multi-scale fusion module
brings that historical motion information into the detection (and embedding) features. What is chosen here, so
that IMA and TG-STFF see the same priors through the same hook:

- the camera-aware motion model is the tracker's (camera-motion compensation + SMTP forecast), as for TG-STFF;
- the motion information at level l is a 3-channel map: the sum of the tracklets' Gaussians at their predicted
  centres (the same kernels as TG-STFF's Eq. 13, :func:`~sctmot.models.fusion.tgstff.gaussian_weights`) and
  their box width and height (in cells) spread by the same kernels;
- the fusion is ``F + σ(conv([F; m])) * conv(m)`` per level (two 3x3 convolutions, the second zero at
  initialisation, so an untrained IMA is the identity, like TG-STFF): motion-guided, but with no use of the
  tracklets' historical appearance (``priors.history`` is ignored), which is the difference the ablation measures.

Example:
    >>> import torch
    >>> fuse = IMAFusion(channels=(16,), strides=(8,))
    >>> priors = TrackPriors(torch.tensor([[[40.0, 30.0]]]), torch.tensor([[[12.0, 8.0]]]), torch.tensor([[True]]))
    >>> x = [torch.randn(1, 16, 12, 16)]
    >>> torch.equal(fuse(x, priors)[0], x[0])  # untrained: the identity
    True
"""

from __future__ import annotations

from typing import ClassVar

import torch
from torch import nn

from sctmot.models.fusion import FUSIONS, FusionModule, TrackPriors
from sctmot.models.fusion.tgstff import gaussian_weights

__all__ = ["IMAFusion", "motion_map"]


def motion_map(priors: TrackPriors, b: int, shape: tuple[int, int], stride: int, support: float) -> torch.Tensor:
    """Image ``b``'s motion information on a ``shape = (H, W)`` grid: ``(3, H, W)`` = Σ_i g_i, Σ_i g_i w_i / s,
    Σ_i g_i h_i / s over its valid tracklets (zeros when it has none)."""
    valid = priors.mask[b]
    if not bool(valid.any()):
        return torch.zeros(3, *shape)
    centres, sizes = priors.positions[b, valid], priors.sizes[b, valid]
    g = gaussian_weights(centres, sizes, shape, stride, support)  # (N, D)
    chans = torch.cat([torch.ones_like(sizes[:, :1]), sizes / stride], 1)  # (N, 3)
    return (chans.T @ g).reshape(3, *shape)


@FUSIONS.register("ima")
class IMAFusion(FusionModule):
    """IMA-style motion-map fusion at every level (see the module docstring).

    Args:
        channels: ``C_l`` per level; strides: their strides.
        support: Gaussian truncation radius in σ (as TG-STFF's).
        history: accepted for a common config with TG-STFF; IMA reads no RoI history.
    """

    RANGES: ClassVar[dict[str, str]] = {"history": "[1, )", "support": "(0, inf)"}

    def __init__(
        self,
        channels: tuple[int, ...] = (),
        strides: tuple[int, ...] = (8, 16, 32),
        support: float = 2.0,
        history: int = 8,
    ) -> None:
        super().__init__(channels, strides)
        self.support, self.history = support, history
        self.gates = nn.ModuleList(nn.Conv2d(c + 3, c, 3, padding=1) for c in self.channels)
        self.values = nn.ModuleList(nn.Conv2d(3, c, 3, padding=1) for c in self.channels)
        for v in self.values:
            nn.init.zeros_(v.weight)
            nn.init.zeros_(v.bias)

    def forward(self, features: list[torch.Tensor], priors: TrackPriors | None) -> list[torch.Tensor]:
        if priors is None or not bool(priors.mask.any()):
            return features
        out = []
        for x, stride, gate, value in zip(features, self.strides, self.gates, self.values, strict=True):
            m = torch.stack([motion_map(priors, b, x.shape[2:], stride, self.support) for b in range(x.shape[0])])
            m = m.to(x.dtype)  # (B, 3, H, W)
            has = priors.mask.any(1).to(x.dtype)[:, None, None, None]  # images without tracklets stay unfused
            out.append(x + has * torch.sigmoid(gate(torch.cat([x, m], 1))) * value(m))
        return out
