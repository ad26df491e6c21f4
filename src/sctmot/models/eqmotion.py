"""EqMotion baseline (Xu et al., CVPR 2023): equivariant geometric feature learning with invariant
interaction reasoning, re-implemented from the paper's description.

Every agent i carries an **equivariant** geometric feature ``G_i ∈ R^{C×2}`` (C coordinate channels
that rotate and translate with the input) and an **invariant** pattern feature ``h_i ∈ R^H``:

- initialisation: ``G_i = W_g [X_i − X̄ ; V_i]`` (a linear map along the time/channel axis, so it
  commutes with rotations; X̄ is the swarm's mean position over agents and time, which makes G
  translation invariant) and ``h_i = φ_h(|v_t|, cos∠(v_t, v_{t−1}), sin∠(v_t, v_{t−1}))``;
- invariant interaction reasoning: edge-type probabilities
  ``e_ij = softmax(φ_e(h_i, h_j, ‖G_i − G_j‖_c))`` over R relation types, from invariant inputs only;
- L equivariant feature-learning layers, each with
  inner-agent attention ``G_i ← Ḡ_i + (1 + tanh φ_a(h_i)) ⊙ (G_i − Ḡ_i)`` (Ḡ_i the channel mean),
  inter-agent aggregation ``G_i ← G_i + 1/(N−1) Σ_j tanh(Σ_r e_ij,r φ_r(m_ij)) ⊙ (G_i − G_j) / (1 + ‖G_i − G_j‖)``
  with invariant messages ``m_ij = φ_m(h_i, h_j, ‖G_i − G_j‖_c, ⟨G_i, G_j⟩_c)``,
  the equivariant non-linearity ``G_i ← G_i ⊙ (1 + tanh φ_n(h_i, ‖G_i‖_c))`` and
  ``h_i ← LN(h_i + φ_u(h_i, Σ_j m_ij))``;
- output: ``Y_i = anchor_i + W_out G_i / disp_scale`` (a linear map C → P per coordinate), with the
  same anchors as SMTP (``cv``: the mean-velocity extrapolation, ``kalman``: the Kalman filter's forecast,
  W_out starting at zero for both; ``last``: the last position). All three are linear in the positions with
  weights summing to one, so equivariance is kept.

Deterministic single prediction, same normalised coordinates, displacement output and training
loop (Eq. 11 loss) as SMTP, so the comparison is fair. Padded agents are masked out of every mean
and message. The model is equivariant to rotations and translations of the normalised input and
to permutations of agents.

Example:
    >>> import torch
    >>> m = EqMotion(EqMotionConfig(history=4, horizon=3, channels=8, hidden=16, layers=2))
    >>> m(torch.rand(2, 5, 4, 2), torch.ones(2, 5, dtype=torch.bool)).shape
    torch.Size([2, 5, 3, 2])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import torch
from torch import nn

from sctmot.config import check_choices, check_ranges
from sctmot.motion.geometry import Forecaster, anchor_displacement, first_differences


@dataclass
class EqMotionConfig:
    """EqMotion hyperparameters."""

    history: int = 8
    horizon: int = 12
    channels: int = 64
    hidden: int = 128
    layers: int = 4
    edge_types: int = 2
    pos_scale: float = 4.0
    vel_scale: float = 100.0
    disp_scale: float = 20.0
    anchor: str = "cv"

    #: Intervals of the numeric fields (:func:`sctmot.config.check_ranges`; other ints >= 0, floats finite).
    RANGES: ClassVar[dict[str, str]] = {
        "history": "[1, 1000]",  # the upper bounds keep a typo from exhausting memory
        "horizon": "[1, 1000]",
        "channels": "[1, 16384]",
        "hidden": "[1, 16384]",
        "layers": "[1, 1000]",
        "edge_types": "[1, 1000]",
        "pos_scale": "(0, inf)",
        "vel_scale": "(0, inf)",
        "disp_scale": "(0, inf)",
    }
    CHOICES: ClassVar[dict[str, tuple[str, ...]]] = {"anchor": ("cv", "kalman", "last")}

    def __post_init__(self) -> None:
        check_ranges(self, "eqmotion config", self.RANGES)
        check_choices(self, "eqmotion config", self.CHOICES)


def safe_norm(x: torch.Tensor, dim: int = -1) -> torch.Tensor:
    """Euclidean norm with a finite gradient at 0 (coincident agents, zero velocities)."""
    return (x.pow(2).sum(dim) + 1e-12).sqrt()


def _mlp(c_in: int, hidden: int, c_out: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(c_in, hidden), nn.SiLU(), nn.Linear(hidden, c_out))


class EqLayer(nn.Module):
    """One equivariant feature-learning layer (inner-agent attention, inter-agent aggregation,
    equivariant non-linearity, invariant update).

    For stability (as in EGNN-style coordinate updates) the coordinate weights are bounded by tanh,
    relative vectors are normalised by ``1 + ‖G_i − G_j‖`` and invariant inputs are layer-normalised.
    """

    def __init__(self, channels: int, hidden: int, edge_types: int) -> None:
        super().__init__()
        self.att = _mlp(hidden, hidden, channels)
        self.msg_norm = nn.LayerNorm(2 * hidden + 2 * channels)
        self.msg = _mlp(2 * hidden + 2 * channels, hidden, hidden)
        self.edge_w = nn.ModuleList(nn.Linear(hidden, channels) for _ in range(edge_types))
        self.gate_norm = nn.LayerNorm(hidden + channels)
        self.gate = _mlp(hidden + channels, hidden, channels)
        self.upd = _mlp(2 * hidden, hidden, hidden)
        self.h_norm = nn.LayerNorm(hidden)

    def forward(self, g: torch.Tensor, h: torch.Tensor, edges: torch.Tensor, pair: torch.Tensor) -> tuple:
        # g (B, N, C, 2), h (B, N, H), edges (B, N, N, R), pair (B, N, N) valid i != j
        g_bar = g.mean(2, keepdim=True)
        g = g_bar + (1 + torch.tanh(self.att(h)))[..., None] * (g - g_bar)  # inner-agent attention
        n = g.shape[1]
        diff = g[:, :, None] - g[:, None]  # (B, N, N, C, 2)
        dist = safe_norm(diff, dim=-1)  # (B, N, N, C)
        dot = (g[:, :, None] * g[:, None]).sum(-1)  # (B, N, N, C)
        hi, hj = h[:, :, None].expand(-1, -1, n, -1), h[:, None].expand(-1, n, -1, -1)
        m = self.msg(self.msg_norm(torch.cat([hi, hj, dist, dot], -1))) * pair[..., None]  # (B, N, N, H)
        w = torch.tanh(sum(edges[..., r : r + 1] * lin(m) for r, lin in enumerate(self.edge_w)))  # (B, N, N, C)
        denom = pair.sum(2).clamp(min=1.0)[:, :, None, None]
        rel = diff / (1 + dist[..., None])
        g = g + (w[..., None] * rel * pair[..., None, None]).sum(2) / denom  # inter-agent aggregation
        gate = self.gate(self.gate_norm(torch.cat([h, safe_norm(g, dim=-1)], -1)))
        g = g * (1 + torch.tanh(gate))[..., None]  # equivariant non-linearity, gain in (0, 2)
        h = self.h_norm(h + self.upd(torch.cat([h, m.sum(2) / denom[..., 0]], -1)))
        return g, h


class EqMotion(Forecaster):
    """EqMotion on normalised coordinates: ``forward(positions (B, N, T, 2), mask (B, N), embeddings=None)
    -> (B, N, P, 2)``. Appearance embeddings are accepted for interface parity and ignored."""

    #: :func:`safe_norm`'s ``1e-12`` sets the norms of a hovering UAV's velocities, and the exporter's optimiser
    #: drops it (forecasts up to 8.6e-4 px from PyTorch's).
    export_optimised = False

    def __init__(self, config: EqMotionConfig | None = None) -> None:
        super().__init__()
        c = self.config = config or EqMotionConfig()
        self.w_g = nn.Linear(2 * c.history, c.channels, bias=False)  # bias would break equivariance
        self.init_h = nn.Sequential(_mlp(3 * c.history, c.hidden, c.hidden), nn.LayerNorm(c.hidden))
        self.edge_norm = nn.LayerNorm(2 * c.hidden + c.channels)
        self.edge = _mlp(2 * c.hidden + c.channels, c.hidden, c.edge_types)
        self.layers = nn.ModuleList(EqLayer(c.channels, c.hidden, c.edge_types) for _ in range(c.layers))
        self.w_out = nn.Linear(c.channels, c.horizon, bias=False)
        if c.anchor in ("cv", "kalman"):  # start from the anchor's forecast
            nn.init.zeros_(self.w_out.weight)

    def displacement(
        self, positions: torch.Tensor, mask: torch.Tensor, embeddings: torch.Tensor | None = None
    ) -> torch.Tensor:
        c = self.config
        b, n, t, _ = positions.shape
        mask = mask.bool()
        mf = mask.to(positions.dtype)
        pos = positions * mf[:, :, None, None]
        vel = first_differences(pos)  # (B, N, T, 2)
        center = (pos * mf[:, :, None, None]).sum((1, 2), keepdim=True) / (mf.sum(1) * t).clamp(min=1)[
            :, None, None, None
        ]  # X̄ (B, 1, 1, 2)
        x = torch.cat([(pos - center) * c.pos_scale, vel * c.vel_scale], 2)  # (B, N, 2T, 2)
        g = self.w_g(x.transpose(2, 3)).transpose(2, 3)  # (B, N, C, 2)
        speed = safe_norm(vel, dim=-1) * c.vel_scale  # (B, N, T)
        prev = torch.cat([vel[:, :, :1], vel[:, :, :-1]], 2)
        cross = prev[..., 0] * vel[..., 1] - prev[..., 1] * vel[..., 0]
        dotv = (prev * vel).sum(-1)
        norm = (safe_norm(prev, dim=-1) * safe_norm(vel, dim=-1)).clamp(min=1e-9)
        h = self.init_h(torch.cat([speed, dotv / norm, cross / norm], -1))  # (B, N, H)
        pair = (mask[:, :, None] & mask[:, None]) & ~torch.eye(n, dtype=torch.bool, device=pos.device)
        pair = pair.to(pos.dtype)
        dist = safe_norm(g[:, :, None] - g[:, None], dim=-1)  # (B, N, N, C)
        hi, hj = h[:, :, None].expand(-1, -1, n, -1), h[:, None].expand(-1, n, -1, -1)
        edges = torch.softmax(self.edge(self.edge_norm(torch.cat([hi, hj, dist], -1))), -1)  # (B, N, N, R)
        for layer in self.layers:
            g, h = layer(g, h, edges, pair)
        disp = self.w_out(g.transpose(2, 3)).transpose(2, 3) / c.disp_scale  # (B, N, P, 2)
        return anchor_displacement(pos, c.horizon, c.anchor) + disp
