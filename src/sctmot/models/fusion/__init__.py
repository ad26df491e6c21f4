"""The fusion hook between the detector's neck and head: ``fuse(features, priors) -> features``.

A fusion module receives the neck's multi-scale maps (strides 8/16/32) and optional track
priors (SMTP's predicted positions, box sizes, historical RoI features) and must return maps of
the same shapes, so the detection head never changes. TG-STFF (paper Eq. 12-17,
:mod:`sctmot.models.fusion.tgstff`) and the IMA baseline (:mod:`sctmot.models.fusion.ima`) register here;
``identity`` is the default.

Example:
    >>> import torch
    >>> fuse = FUSIONS.build("identity")
    >>> x = [torch.ones(1, 8, 4, 4)]
    >>> fuse(x, None)[0] is x[0]
    True
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import torch
from torch import nn

from sctmot.registry import Registry, check_settings

FUSIONS: Registry[type[nn.Module]] = Registry(
    "fusion", plugins=("sctmot.models.fusion.tgstff", "sctmot.models.fusion.ima")
)


@dataclass
class TrackPriors:
    """Per-image track information a fusion module may use; all coordinates in the detector's input pixels.

    Attributes:
        positions: ``(B, N, 2)`` predicted centres ``C_pred`` of N tracklets for this frame.
        sizes: ``(B, N, 2)`` tracklet box sizes ``(w, h)``.
        mask: ``(B, N)`` bool, valid tracklets.
        history: optional historical RoI features ``F_D`` of the tracklets, one ``(B, N, T, C_l)`` tensor per
            level (Eq. 12: the max-pooled RoI-Align of each tracklet's box on that level's map of frames
            t-T .. t-1, :func:`~sctmot.models.fusion.tgstff.roi_features`).
        strides: the strides of the feature levels, finest first.
    """

    positions: torch.Tensor
    sizes: torch.Tensor
    mask: torch.Tensor
    history: list[torch.Tensor] | None = None
    strides: tuple[int, ...] = (8, 16, 32)


class FusionModule(nn.Module):
    """Base class of fusion hooks. Subclasses take ``channels`` (per level) and ``strides`` keywords."""

    #: Whether ``forward`` reads the priors; the pipeline builds them (a forecast per frame) only for such modules.
    uses_priors: bool = True
    #: Whether it reads the tracklets' RoI histories (``priors.history``); the pipeline then records them.
    uses_history: bool = False
    #: Intervals of its numeric settings (:func:`~sctmot.config.check_value`), checked by :func:`build_fusion`.
    RANGES: ClassVar[dict[str, str]] = {}
    #: The allowed values of its text settings.
    CHOICES: ClassVar[dict[str, tuple[str, ...]]] = {}

    def __init__(self, channels: tuple[int, ...] = (), strides: tuple[int, ...] = (8, 16, 32)) -> None:
        super().__init__()
        for name, values in (("channels", channels), ("strides", strides)):
            ints = isinstance(values, tuple | list) and all(type(v) is int for v in values)  # not bools, not floats
            if not ints or any(v < 1 for v in values):
                raise TypeError(f"{type(self).__name__}: {name} must be a tuple of positive ints, got {values!r}")
        if channels and len(channels) != len(strides):
            raise ValueError(f"{type(self).__name__}: {len(channels)} levels of channels but {len(strides)} strides")
        self.channels = tuple(channels)
        self.strides = tuple(strides)

    def forward(self, features: list[torch.Tensor], priors: TrackPriors | None) -> list[torch.Tensor]:
        raise NotImplementedError


@FUSIONS.register("identity")
class IdentityFusion(FusionModule):
    """No fusion: returns the features unchanged (the detector without TG-STFF / IMA)."""

    uses_priors = False

    def forward(self, features: list[torch.Tensor], priors: TrackPriors | None) -> list[torch.Tensor]:
        return features


def build_fusion(name: str, channels: tuple[int, ...], strides: tuple[int, ...] = (8, 16, 32), **kw) -> FusionModule:
    """Build the fusion module registered as ``name`` for maps with ``channels`` per level.

    The settings ``kw`` (a recipe's ``fusion_kwargs``) are checked first: each must be a keyword of the module,
    of its default's type (an int where the default is an int; a number where it is a float) and inside the
    module's ``RANGES`` (other ints >= 0, other floats finite), so ``heads: 0`` is one error, not a
    ZeroDivisionError inside the constructor.

    Example:
        >>> build_fusion("tgstff", (16,), (8,), heads=0)
        Traceback (most recent call last):
        ...
        sctmot.errors.SctmotError: fusion 'tgstff': heads = 0 is out of range [1, )
    """
    check_fusion_kwargs(name, kw)
    return FUSIONS.build(name, channels=channels, strides=strides, **kw)


def check_fusion_kwargs(name: str, kw: dict[str, Any]) -> None:
    """The checks of :func:`build_fusion` on the settings ``kw`` of fusion ``name``, without building it."""
    cls = FUSIONS.get(name)
    check_settings(cls, kw, f"fusion {name!r}", cls.RANGES, cls.CHOICES)
