"""TG-STFF: trajectory-guided spatio-temporal feature fusion (paper Sec. III-C, Eq. 12–17, Fig. 3).

Per level l (stride s_l, ``C_l`` channels, ``D_l = H_l W_l`` cells), with ``F'`` the level's map as ``(D_l, C_l)``:

- **Eq. 12** (:func:`roi_features`): ``f_{t_j,i} = P_max(RoIAlign(F_{t_j}, B_i))``, the tracklet's box on level l's
  map of frame t_j, max-pooled to a ``C_l`` vector; kept for the last T frames per tracklet (``F_D``).
- **Eq. 13** (:meth:`TGSTFF.predictive_map`): ``P(x, y) = Σ_i W_cat(F_i) g_i(x, y)``; the paper writes
  ``W_cat ∈ R^{f×C_l}`` for the ``T×f`` history ``F_i``: we read it as acting on the concatenation,
  ``Linear(T·C_l -> C_l)``. ``g_i`` is a Gaussian at ``C_pred(i)`` with ``σ_i = max(sqrt(w_i h_i) / (2 s_l), 1)``
  cells (the tracklet's size at that scale, floor one cell), truncated to zero beyond ``support · σ_i``, so the map
  is exactly zero away from the tracklets.
- **Eq. 14**: ``H = (sigmoid(F' W_1) * MHA(F', P', P')) W_o1``, 4 heads; ``W_o1`` is the attention's output
  projection, applied after the gate as the equation writes it.
- **Eq. 15**: ``F'' = F' + (sigmoid(F' W_2) * MHA([F'; H], [F'; H], F')) W_o2``: queries and keys from the
  channel concatenation (``2 C_l -> C_l``), values from ``F'``.
- **Eq. 16–17**: ``F''`` reshaped to ``(C_l, H_l, W_l)``; the levels' maps are ``M_t``, the head's input.

Choices the paper leaves open: the gates' σ is the logistic sigmoid; ``W_o2`` starts at zero, so an untrained
TG-STFF is the identity and fine-tuning starts from the unfused detector's outputs; an image with no valid
tracklet is not fused at all (its maps are returned as they are), which is also what the online pipeline does for
the first frames and for tracklets younger than T.

Forms (``form``):

- ``"literal"``: the equations over all ``D_l`` cells (``D_l × D_l`` attention twice): the reference.
- ``"fast"`` (default): Eq. 14 **exactly**: P' is zero outside the support S (the cells some Gaussian reaches), so
  its ``D_l - |S|`` other rows share one key ``W_k·0 + b_k`` and one value ``b_v``; attention over S plus that one
  background key, whose logit carries ``log(D_l - |S|)``, is the literal attention to float rounding. Eq. 15 is
  **local**: the window cells (S dilated by ``window`` cells) are split among the tracklets by nearest predicted
  centre, each tracklet's cells attend to each other only, and ``F'' = F'`` outside the windows. That drops the
  literal form's update of far cells and its long-range keys: the form's only error, zero while ``W_o2 = 0``
  (tested), measured against the literal form by :func:`form_difference` (meaningful on trained weights: with
  random ones the dropped far-cell updates are as large as any).

Example:
    >>> import torch
    >>> fuse = TGSTFF(channels=(16, 32), strides=(8, 16), history=2)
    >>> feats = [torch.randn(1, 16, 12, 16), torch.randn(1, 32, 6, 8)]
    >>> priors = TrackPriors(torch.tensor([[[40.0, 30.0]]]), torch.tensor([[[12.0, 8.0]]]), torch.tensor([[True]]),
    ...                      [torch.randn(1, 1, 2, 16), torch.randn(1, 1, 2, 32)], (8, 16))
    >>> [tuple(f.shape) for f in fuse(feats, priors)]
    [(1, 16, 12, 16), (1, 32, 6, 8)]
"""

from __future__ import annotations

import contextlib
import math
from typing import ClassVar

import torch
from torch import nn
from torch.nn import functional as F
from torch.nn.attention import SDPBackend, sdpa_kernel

from sctmot.errors import SctmotError
from sctmot.models.fusion import FUSIONS, FusionModule, TrackPriors

__all__ = ["TGSTFF", "form_difference", "gaussian_weights", "roi_features"]


def roi_features(feature_map: torch.Tensor, boxes: list[torch.Tensor], stride: int, size: int = 3) -> torch.Tensor:
    """Eq. 12: max-pooled RoI-Align of ``boxes`` on one level's map.

    Args:
        feature_map: ``(B, C, H, W)``.
        boxes: per image ``(K_b, 4)`` xyxy boxes in input pixels.
        stride: the level's stride (``spatial_scale = 1 / stride``).
        size: RoI-Align output grid before the max-pool.

    Returns:
        ``(ΣK_b, C)`` one vector per box, images in order.
    """
    from torchvision.ops import roi_align

    rois = roi_align(feature_map, [b.to(feature_map.dtype) for b in boxes], (size, size), 1.0 / stride, 2, True)
    return rois.amax((2, 3))  # (K, C, size, size) -> (K, C)


def gaussian_weights(
    centres: torch.Tensor, sizes: torch.Tensor, shape: tuple[int, int], stride: int, support: float
) -> torch.Tensor:
    """Eq. 13's kernels ``g_i`` on a ``shape = (H, W)`` grid of cells: ``(N, H·W)``, zero beyond ``support · σ_i``.

    ``centres`` ``(N, 2)`` and box ``sizes`` ``(N, 2)`` are in input pixels; cell ``(x, y)`` has its centre at
    ``((x + 0.5) s, (y + 0.5) s)``; ``σ_i = max(sqrt(w_i h_i) / (2 s), 1)`` cells.

    Example:
        >>> g = gaussian_weights(torch.tensor([[20.0, 12.0]]), torch.tensor([[8.0, 8.0]]), (4, 6), 8, 3.0)
        >>> int(g.argmax()), g.shape  # cell (x=2, y=1)
        (8, torch.Size([1, 24]))
    """
    h, w = shape
    ys, xs = torch.meshgrid(torch.arange(h, dtype=centres.dtype), torch.arange(w, dtype=centres.dtype), indexing="ij")
    cells = torch.stack([xs.flatten(), ys.flatten()], -1) + 0.5  # (D, 2) in cells
    sigma = (sizes.clamp(min=0).prod(-1).sqrt() / (2 * stride)).clamp(min=1.0)  # (N,)
    d2 = ((cells[None] - centres[:, None] / stride) ** 2).sum(-1) / sigma[:, None] ** 2  # (N, D)
    return torch.where(d2 <= support**2, torch.exp(-0.5 * d2), torch.zeros_like(d2))


def _attend(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, heads: int, mask: torch.Tensor | None = None):
    """Multi-head scaled dot-product attention of projected ``q`` ``(..., Lq, C)`` over ``k``, ``v`` ``(..., Lk, C)``;
    ``mask`` broadcasts to ``(..., heads, Lq, Lk)`` (bool: which keys count; float: added to the logits). Returns
    ``(..., Lq, C)`` (heads concatenated)."""
    c = q.shape[-1]

    def split(x: torch.Tensor) -> torch.Tensor:
        return x.unflatten(-1, (heads, c // heads)).transpose(-3, -2)  # (..., h, L, C/h)

    # training runs on PyTorch's math kernel: from the same stage-3 checkpoint the default CPU kernel's backward gave
    # gradient norms of 1e4-7e7 and a NaN late in an epoch where the math kernel's stayed below 17 (BENCHMARKS.md,
    # "Stage 3 on synthetic and replayed clips"); inference keeps the default, faster kernel
    training = torch.is_grad_enabled() and any(x.requires_grad for x in (q, k, v))
    with sdpa_kernel(SDPBackend.MATH) if training else contextlib.nullcontext():
        out = F.scaled_dot_product_attention(split(q), split(k), split(v), attn_mask=mask)
    return out.transpose(-3, -2).flatten(-2)


class _Level(nn.Module):
    """TG-STFF's weights at one level (``C`` channels, history T)."""

    def __init__(self, c: int, history: int) -> None:
        super().__init__()
        self.w_cat = nn.Linear(history * c, c)  # Eq. 13
        self.q1, self.k1, self.v1 = nn.Linear(c, c), nn.Linear(c, c), nn.Linear(c, c)  # Eq. 14
        self.gate1, self.out1 = nn.Linear(c, c), nn.Linear(c, c)
        self.q2, self.k2, self.v2 = nn.Linear(2 * c, c), nn.Linear(2 * c, c), nn.Linear(c, c)  # Eq. 15
        self.gate2, self.out2 = nn.Linear(c, c), nn.Linear(c, c)
        nn.init.zeros_(self.out2.weight)  # an untrained TG-STFF is the identity
        nn.init.zeros_(self.out2.bias)


@FUSIONS.register("tgstff")
class TGSTFF(FusionModule):
    """Trajectory-guided spatio-temporal feature fusion at every level (see the module docstring).

    Args:
        channels: ``C_l`` per level, finest first.
        strides: the levels' strides.
        history: T, frames of RoI features per tracklet.
        heads: attention heads (paper: 4).
        support: Gaussian truncation radius in σ (default 2: weights below e^-2 are cut; 3 costs about 1.5x more).
        form: ``"fast"`` (default) or ``"literal"``.
        window: the fast form's Eq. 15 window: cells within this many cells of the support (default 0: the
            support itself; 2 costs about 2x more at 20 tracklets, ``benchmarks/fusion_cost.py``).
    """

    uses_history = True
    RANGES: ClassVar[dict[str, str]] = {"history": "[1, )", "heads": "[1, )", "support": "(0, inf)"}
    CHOICES: ClassVar[dict[str, tuple[str, ...]]] = {"form": ("fast", "literal")}

    def __init__(
        self,
        channels: tuple[int, ...] = (),
        strides: tuple[int, ...] = (8, 16, 32),
        history: int = 8,
        heads: int = 4,
        support: float = 2.0,
        form: str = "fast",
        window: int = 0,
    ) -> None:
        super().__init__(channels, strides)
        if form not in ("fast", "literal"):
            raise ValueError(f"TG-STFF form must be 'fast' or 'literal', got {form!r}")
        if any(c % heads for c in self.channels):
            raise SctmotError(f"TG-STFF: {heads} heads must divide every level's channels {self.channels}")
        self.history, self.heads, self.support, self.form, self.window = history, heads, support, form, window
        self.levels = nn.ModuleList(_Level(c, history) for c in self.channels)

    def forward(self, features: list[torch.Tensor], priors: TrackPriors | None) -> list[torch.Tensor]:
        if priors is None or priors.history is None or not bool(priors.mask.any()):
            return features
        out = []
        for x, stride, layer, hist in zip(features, self.strides, self.levels, priors.history, strict=True):
            items = []
            for b in range(x.shape[0]):
                valid = priors.mask[b]
                if not bool(valid.any()):
                    items.append(x[b])
                    continue
                fused = self._fuse(layer, x[b], stride, priors.positions[b, valid], priors.sizes[b, valid],
                                   hist[b, valid])  # fmt: skip
                items.append(fused)
            out.append(torch.stack(items))
        return out

    def predictive_map(
        self, layer: _Level, shape: tuple[int, int], stride: int, centres: torch.Tensor, sizes: torch.Tensor,
        history: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor]:  # fmt: skip
        """Eq. 13: ``P'`` ``(D, C)`` and the support ``(D,)`` (cells some Gaussian reaches) of ``N`` tracklets."""
        g = gaussian_weights(centres, sizes, shape, stride, self.support)  # (N, D)
        proj = layer.w_cat(history.flatten(1).to(g.dtype))  # (N, T*C) -> (N, C)
        return g.T @ proj, (g > 0).any(0)

    def _fuse(
        self, layer: _Level, x: torch.Tensor, stride: int, centres: torch.Tensor, sizes: torch.Tensor,
        history: torch.Tensor,
    ) -> torch.Tensor:  # fmt: skip
        """Eq. 13–16 for one image's level map ``x`` ``(C, H, W)`` and its valid tracklets."""
        c, h, w = x.shape
        f1 = x.flatten(1).T  # (D, C): F'
        pred, support = self.predictive_map(layer, (h, w), stride, centres, sizes, history)
        if self.form == "literal":
            hh = self._eq14(layer, f1, layer.k1(pred), layer.v1(pred), None)
            return (f1 + self._eq15(layer, f1, hh)).T.reshape(c, h, w)
        # fast: Eq. 14 exactly over the support plus one shared background key, Eq. 15 inside the window
        near = F.max_pool2d(support.reshape(1, 1, h, w).to(x.dtype), 2 * self.window + 1, 1, self.window)
        cells = torch.nonzero(near.flatten() > 0)[:, 0]  # (|W|,)
        k, v = layer.k1(pred[support]), layer.v1(pred[support])  # (|S|, C)
        rest = f1.shape[0] - k.shape[0]
        bias = torch.zeros(k.shape[0], dtype=x.dtype)
        if rest:  # the D - |S| zero rows of P': one key and one value, counted rest times
            k, v = torch.cat([k, layer.k1.bias[None]]), torch.cat([v, layer.v1.bias[None]])
            bias = torch.cat([bias, torch.tensor([math.log(rest)], dtype=x.dtype)])
        order, counts = self._windows(cells, w, centres / stride)
        rows = cells[order]  # window cells grouped by tracklet
        fw = f1[rows]  # (|W|, C)
        hh = self._eq14(layer, fw, k, v, bias[None, None])
        out = f1.clone()
        out[rows] = fw + self._eq15(layer, fw, hh, counts.tolist())  # each tracklet's window attends to itself
        return out.T.reshape(c, h, w)

    @staticmethod
    def _windows(cells: torch.Tensor, width: int, centres: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The window cells ``cells`` (flat indices on a ``width``-wide grid) split among the tracklets by nearest
        predicted centre (``centres`` ``(N, 2)`` in cells): the order of ``cells`` that groups them and the group
        sizes."""
        xy = torch.stack([cells % width, cells // width], -1).to(centres.dtype) + 0.5  # (|W|, 2)
        owner = torch.cdist(xy, centres).argmin(1)  # (|W|,)
        order = torch.argsort(owner, stable=True)
        return order, torch.unique_consecutive(owner[order], return_counts=True)[1]

    def _eq14(self, layer: _Level, f1: torch.Tensor, k: torch.Tensor, v: torch.Tensor, mask: torch.Tensor | None):
        """Eq. 14: ``H = (sigmoid(F' W_1) * MHA(F', P', P')) W_o1`` for query rows ``f1`` ``(L, C)``."""
        att = _attend(layer.q1(f1), k, v, self.heads, mask)
        return layer.out1(torch.sigmoid(layer.gate1(f1)) * att)

    def _eq15(self, layer: _Level, f1: torch.Tensor, hh: torch.Tensor, groups: list[int] | None = None):
        """Eq. 15's residual ``(sigmoid(F' W_2) * MHA([F'; H], [F'; H], F')) W_o2`` over rows ``f1`` ``(L, C)``;
        with ``groups`` (sizes of consecutive row blocks) each block attends to itself only."""
        fh = torch.cat([f1, hh], -1)  # (L, 2C)
        q, k, v = layer.q2(fh), layer.k2(fh), layer.v2(f1)
        if groups is None:
            att = _attend(q, k, v, self.heads)
        else:
            blocks = zip(q.split(groups), k.split(groups), v.split(groups), strict=True)
            att = torch.cat([_attend(*x, self.heads) for x in blocks])
        return layer.out2(torch.sigmoid(layer.gate2(f1)) * att)


def form_difference(module: TGSTFF, features: list[torch.Tensor], priors: TrackPriors) -> list[dict[str, float]]:
    """Per level, how far ``module``'s fast form is from its literal form on ``features``: the largest absolute
    difference and its ratio to the literal form's largest update ``|F'' - F'|``."""
    form = module.form
    try:
        module.form = "literal"
        lit = module(features, priors)
        module.form = "fast"
        fast = module(features, priors)
    finally:
        module.form = form
    out = []
    for x, a, b in zip(features, lit, fast, strict=True):
        diff, update = float((a - b).abs().max()), float((a - x).abs().max())
        out.append({"max_abs": diff, "relative": diff / update if update > 0 else 0.0})
    return out
