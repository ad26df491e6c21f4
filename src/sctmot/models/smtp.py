"""SMTP: Swarm Motion-aware Trajectory Prediction (paper Sec. III-B, Eq. 1–11, Fig. 2).

Coordinates are box centres normalised by image width/height (DESIGN §2). The network predicts
**displacements from the last observed position**, in normalised units times ``disp_scale``
(Eq. 10's output space, re-anchored: ``C^pred = c_{t-1} + out / disp_scale``), which trains far
better than absolute positions and is the same output space. The decoder's output is read
according to ``anchor`` (its last layer starts at zero, so training starts from the anchor's
forecast and the network learns corrections: a learned model that must rediscover the velocity scale of
every sequence generalises poorly to slow sequences):

- ``"kalman"`` (default): ``C^pred_k = KF_k(c_{t-T} … c_{t-1}) + out_k / disp_scale``, the forecast of the
  constant-velocity Kalman filter of :mod:`sctmot.motion.kalman` (a fixed linear map of the history,
  see :func:`~sctmot.motion.kalman.kalman_weights`): SMTP learns what the filter misses instead of re-learning it;
- ``"cv-gain"``: per step k a speed gain ``g_k`` and a residual ``r_k``,
  ``C^pred_k = c_{t-1} + (Σ_{j<=k} (1 + g_j)) v̄ + r_k / disp_scale`` with ``v̄ = (c_{t-1} - c_{t-T}) / (T-1)``:
  the gains let the model reproduce the frames where annotations hold a box (frame-rate
  conversion in UAVSwarm: every 5th or 6th frame repeats) and speed changes, in proportion to the
  speed; the residual bends the path;
- ``"cv"``: ``C^pred_k = c_{t-1} + k v̄ + out_k / disp_scale``;
- ``"last"``: ``C^pred_k = c_{t-1} + out_k / disp_scale``.

(With ``swarm_frame="velocity"`` the residual ``out_k`` is read in the swarm's frame instead, below.)

Reading of the paper (DESIGN §2 reading notes), each a config field where it is a choice:

- the projections W_{c_i}, W_{v_i}, W_{e_i} are shared by all agents;
- velocities are first differences, ``v_{t-T} = 0`` (its predecessor is not in the window);
- the frame Eq. 2 works in (``swarm_frame``):

  - ``"velocity"`` (default): the swarm's own frame. Origin the swarm mean at the first history
    frame, x-axis along the swarm mean velocity ``v̄_sw`` (Eq. 1 averaged over the history),
    velocities in units of the swarm speed ``s = |v̄_sw|`` (floored at ``speed_floor``), positions
    in units of the swarm's travel over the history ``s (T - 1)`` (relative positions through
    ``asinh``, which keeps a spread-out or hovering swarm's layout in range), and the decoder's residual read
    in the frame, in units of ``s``. The model is then translation, rotation and (above the floor)
    scale equivariant, like a Kalman filter: it cannot tie its forecast to how fast or where on the
    screen the few training swarms flew (a model that can learns "fast swarms slow down" from a few
    recordings and overshoots on a swarm that keeps going);
  - ``"first"``: translation only (origin as above, image axes, velocities times ``vel_scale``,
    residual divided by ``disp_scale``);
  - ``"image"``: absolute image coordinates (centred at 0.5), with which the model can memorise where on
    the screen the few training swarms moved;
- Eq. 4 attends over time within each agent, Eq. 7 over agents within each frame with padded
  agents masked; both k = 8 heads, d_k = f / k;
- a learned per-step time embedding is added to the queries E (with E = 0, trajectory-only
  data, every step would otherwise ask the same query); with ``motion_queries`` the queries are
  ``E + M`` (Eq. 4) and ``E + A`` (Eq. 7): with E = 0 the paper's queries are the same for every agent, so
  Eq. 7's output is one vector per frame shared by the whole swarm and Eq. 4's a fixed pooling of an
  agent's steps; adding the motion features lets each agent ask its own question (self-attention when
  E = 0, appearance-led once embeddings exist); ``causal_attention`` masks Eq. 4 so that
  step τ only sees steps <= τ, making the whole encoder causal like Eq. 8's convolution;
- Eq. 5 neighbours: the ``ne`` nearest agents at the last history frame within radius
  ``radius`` × image diagonal (normalised coordinates); missing neighbours contribute zero;
- ``embed_residual`` (off by default, not in the paper): in Eq. 4 and 7, E only forms the queries, so it can
  re-weight which steps and neighbours are attended but cannot carry what it holds (a UAV's tilt) into O_st; with
  it, ``O_st += W_eo E`` (a third term of Eq. 9's residual, ``W_eo`` zero at initialisation) gives E a value path.
  Measured by ``benchmarks/smtp_appearance.py`` (docs/appearance.md);
- Eq. 8–9: two dilated causal conv layers (left padding, K = 3, r = 2) with SiLU between them;
- how it is computed (the same values as the literal layers, to float rounding; tested): Eq. 2, 3, 5 and 6 are
  linear, so the features up to Eq. 4's and Eq. 7's keys and values are affine maps of a few raw numbers per
  agent-frame (:class:`Affine`) and the following projections fold into those maps (cached at inference); Σ_j A_ij is
  computed from neighbour sums instead of one ``W_ne_fuse`` per pair; with E = 0 and the paper's queries,
  Eq. 7's query and output are one vector per frame, computed once for the swarm; the causal convolution is a
  matmul over shifted copies. The tracker runs SMTP every frame, so this is its hot path;
- Eq. 10 "extends O_st along the temporal axis" before the two-layer MLP (``decode``): ``"flatten"`` (the
  default) decodes from all T steps concatenated, ``(T · d_out)`` features, so W_0 sees each step's
  features directly; ``"last"`` from the last history step's ``d_out`` features only (the causal
  convolution has summarised the window into it; weights files written before this option existed
  load with it).

Example:
    >>> import torch
    >>> m = SMTP(SMTPConfig(history=4, horizon=3, f=32, heads=4, embed_dim=8, d_out=32, decoder_hidden=32))
    >>> pos = torch.rand(2, 5, 4, 2)  # (B, N, T, 2) normalised centres
    >>> mask = torch.tensor([[True] * 5, [True, True, False, False, False]])
    >>> m(pos, mask).shape
    torch.Size([2, 5, 3, 2])
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import torch
from torch import nn
from torch.nn import functional as F

from sctmot.config import check_choices, check_ranges
from sctmot.errors import SctmotError
from sctmot.motion.geometry import Forecaster, anchor_displacement, first_differences, mean_velocity, swarm_mean


@dataclass
class SMTPConfig:
    """SMTP hyperparameters (paper defaults: T = 8, P = 12, f = 128, k = 8, ne = 2, K = 3, r = 2)."""

    history: int = 8
    horizon: int = 12
    f: int = 128
    heads: int = 8
    embed_dim: int = 128
    neighbours: int = 2
    radius: float = 0.25
    kernel: int = 3
    dilation: int = 2
    d_out: int = 128
    decoder_hidden: int = 256
    causal_attention: bool = True
    motion_queries: bool = False
    embed_residual: bool = False
    pos_scale: float = 4.0  # swarm_frame "first" / "image" only
    vel_scale: float = 100.0  # swarm_frame "first" / "image" only
    disp_scale: float = 20.0  # swarm_frame "first" / "image" only
    anchor: str = "kalman"
    decode: str = "flatten"
    swarm_frame: str = "velocity"
    speed_floor: float = 0.002

    #: Intervals of the numeric fields (:func:`sctmot.config.check_ranges`; other ints >= 0, floats finite). The
    #: upper bounds are far above any trained model and keep a typo (``f: 1e12``) from exhausting memory.
    RANGES: ClassVar[dict[str, str]] = {
        "history": "[1, 1000]",
        "horizon": "[1, 1000]",
        "f": "[1, 16384]",
        "heads": "[1, 1024]",
        "embed_dim": "[0, 16384]",
        "neighbours": "[0, 1000]",
        "kernel": "[1, 1000]",
        "dilation": "[1, 1000]",
        "d_out": "[1, 16384]",
        "decoder_hidden": "[1, 16384]",
        "radius": "(0, inf)",
        "pos_scale": "(0, inf)",
        "vel_scale": "(0, inf)",
        "disp_scale": "(0, inf)",
        "speed_floor": "(0, inf)",
    }
    CHOICES: ClassVar[dict[str, tuple[str, ...]]] = {
        "anchor": ("kalman", "cv", "cv-gain", "last"),
        "decode": ("flatten", "last"),
        "swarm_frame": ("velocity", "first", "image"),
    }

    def __post_init__(self) -> None:
        check_ranges(self, "smtp config", self.RANGES)
        check_choices(self, "smtp config", self.CHOICES)
        if self.f % self.heads:
            raise SctmotError(f"smtp config: heads = {self.heads} must divide f = {self.f}")


def swarm_velocity_frame(pos: torch.Tensor, mask: torch.Tensor, floor: float) -> tuple[torch.Tensor, torch.Tensor]:
    """The swarm's frame of ``swarm_frame="velocity"``: rotation onto the swarm mean velocity and its speed.

    Args:
        pos: ``(B, N, T, 2)`` positions (padded agents zero).
        mask: ``(B, N)`` real agents.
        floor: smallest speed used as the unit (a hovering swarm).

    Returns:
        ``(rot, speed)``: ``(B, 2, 2)`` with rows ``[u; u_perp]`` (``u`` the unit mean velocity,
        the image x-axis when the swarm stands still) and ``(B,)`` ``max(|v̄_sw|, floor)``.
    """
    v = swarm_mean(mean_velocity(pos)[:, :, None], mask)[:, 0, 0]  # (B, 2)
    norm = torch.linalg.vector_norm(v, dim=-1)  # (B,)
    x_axis = torch.stack([torch.ones_like(norm), torch.zeros_like(norm)], -1)  # (B, 2)
    u = torch.where(norm[:, None] > 1e-9, v / norm.clamp(min=1e-12)[:, None], x_axis)
    rot = torch.stack([u, torch.stack([-u[:, 1], u[:, 0]], -1)], 1)  # (B, 2, 2)
    return rot, norm.clamp(min=floor)


def nearest_neighbours(
    last: torch.Tensor, mask: torch.Tensor, k: int, radius: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """The ``k`` nearest other real agents within ``radius`` (Eq. 5's Neighbour(i)).

    Args:
        last: ``(B, N, 2)`` positions.
        mask: ``(B, N)`` real agents.
        k: ne.
        radius: L, same units as ``last``.

    Returns:
        ``(idx, valid)``, both ``(B, N, k')`` with ``k' = min(k, N - 1)``; of agents at exactly the same distance the
        lower index is taken first (the same choice in an ONNX export).
    """
    b, n, _ = last.shape
    kk = min(k, n - 1)
    # the exact pairwise distances (cdist switches to a less exact matmul form above 25 agents; ONNX has no cdist)
    d = torch.linalg.vector_norm(last[:, :, None] - last[:, None], dim=-1)  # (B, N, N)
    bad = ~mask[:, None, :] | torch.eye(n, dtype=torch.bool, device=last.device)[None] | (d > radius)
    d = d.masked_fill(bad, math.inf)
    # exact ties (a symmetric formation) go to the lower index, in PyTorch's topk and in an ONNX runtime's alike:
    # float64 keys offset by 1e-13 per index, far below any real difference of two distances
    key = d.double() + torch.arange(n, dtype=torch.float64, device=d.device) * 1e-13
    idx = key.topk(kk, dim=-1, largest=False).indices  # (B, N, k')
    dist = d.gather(-1, idx)
    return idx, torch.isfinite(dist)


class CausalDilatedConv(nn.Module):
    """Eq. 8: ``U(S)_t = Σ_k W_k S_{t-k·r}``, two layers, left padding so step t sees only steps <= t.

    ``forward(s)`` maps ``(…, T, C)`` to ``(…, T, C_out)`` (time second to last). ``forward(s_1, s_2, …)``
    convolves the channel concatenation ``[s_1; s_2; …]`` without building it: each part ``(…, T, C_i)`` meets
    its slice of the first layer's weights and the results are added, so a part with a broadcast leading dim
    (one vector per frame shared by all agents) is convolved once. Each layer is one matmul over the K shifted
    copies of its input: ``nn.Conv1d``'s arithmetic and weights, without its per-call cost at T = 8.
    """

    def __init__(self, c_in: int, c_out: int, kernel: int = 3, dilation: int = 2) -> None:
        super().__init__()
        self.kernel, self.dilation = kernel, dilation
        self.conv1 = nn.Conv1d(c_in, c_out, kernel, dilation=dilation)
        self.conv2 = nn.Conv1d(c_out, c_out, kernel, dilation=dilation)

    def forward(self, *parts: torch.Tensor) -> torch.Tensor:
        w1 = self.conv1.weight.split([p.shape[-1] for p in parts], 1)
        h = sum(self._taps(p, w) for p, w in zip(parts, w1, strict=True)) + self.conv1.bias
        return self._taps(F.silu(h), self.conv2.weight) + self.conv2.bias  # (…, T, C_out)

    def _taps(self, x: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
        """``Σ_k W[:, :, k] x_{t-(K-1-k)·r}`` with zeros before the first step: ``(…, T, C)`` -> ``(…, T, C_out)``."""
        t, r = x.shape[-2], self.dilation
        xp = F.pad(x, (0, 0, (self.kernel - 1) * r, 0))  # (…, T + (K-1)r, C)
        taps = torch.stack([xp[..., k * r : k * r + t, :] for k in range(self.kernel)], -1)  # (…, T, C, K)
        return F.linear(taps.flatten(-2), w.flatten(1))  # Conv1d's (C_out, C, K) layout: a view, no copy


# Layout of a token's raw inputs x, (B, N, T, 17): Eq. 2's four 2-d inputs, then Eq. 5's neighbour terms.
_REL, _DV, _SW, _VSW, _CNT_DV, _SUM_DV, _SUM_DREL, _CNT_VSW, _CNT = 0, 2, 4, 6, 8, 10, 12, 14, 16
_K_M, _K_A = 8, 17  # inputs M (Eq. 3) depends on, inputs A (Eq. 6) depends on


@dataclass
class Affine:
    """An affine map ``x ↦ x A + b`` of a token's raw inputs ``x`` ``(…, k)``: ``A`` ``(k, f)``, ``b`` ``(f,)``.

    Eq. 2, 3, 5 and 6 are linear, so every feature up to the keys and values of Eq. 4 and 7 is an affine map of
    the 17 numbers an agent-frame has (its relative position and velocity, the swarm's, and sums over its
    neighbours). Composing the layers' weights into one ``k × f`` map per key/value projection replaces
    several ``f × f`` matmuls over every agent and frame by one with ``k`` inputs: the same values, several
    times fewer operations on the tracker's per-frame hot path.

    Example:
        >>> lin = nn.Linear(3, 4)
        >>> m = Affine.rows(2, torch.zeros(3), [(0, torch.ones(1, 3))]).then(lin.weight, lin.bias)
        >>> x = torch.tensor([[2.0, 5.0]])
        >>> torch.allclose(m(x), lin(torch.full((1, 3), 2.0)))
        True
    """

    a: torch.Tensor
    b: torch.Tensor

    @staticmethod
    def rows(k: int, bias: torch.Tensor, blocks: list[tuple[int, torch.Tensor]]) -> Affine:
        """The map whose inputs ``off … off + w - 1`` have weights ``block`` ``(w, f)``, the others zero."""
        parts, at = [], 0
        for off, block in sorted(blocks, key=lambda ob: ob[0]):
            parts += [bias.new_zeros(off - at, bias.shape[0]), block]
            at = off + block.shape[0]
        return Affine(torch.cat([*parts, bias.new_zeros(k - at, bias.shape[0])]), bias)

    def then(self, weight: torch.Tensor, bias: torch.Tensor | None = None) -> Affine:
        """``x ↦ W (x A + b) + c``."""
        return Affine(F.linear(self.a, weight), F.linear(self.b, weight, bias))

    def __add__(self, other: Affine) -> Affine:
        return Affine(self.a + other.a, self.b + other.b)

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        return x @ self.a + self.b  # (…, f)


#: How many parameters and submodules any module of the process has registered (the fold cache's parameter lists
#: are read again when it changes).
_REGISTRATIONS = [0]


def _count_registration(*_: Any) -> None:
    _REGISTRATIONS[0] += 1


nn.modules.module.register_module_parameter_registration_hook(_count_registration)
nn.modules.module.register_module_module_registration_hook(_count_registration)


@dataclass
class _Folds:
    """SMTP's weight-only products: M and A (Eq. 3, 6), their key/value projections (Eq. 4, 7) and the
    E = 0 query projections ``(T, f)``."""

    m: Affine
    a: Affine
    tk: Affine
    tv: Affine
    sk: Affine
    sv: Affine
    tq: torch.Tensor
    sq: torch.Tensor


def attention(
    att: nn.MultiheadAttention, q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, **sdpa: Any
) -> torch.Tensor:
    """``att``'s multi-head attention on already projected ``q`` ``(…, L_q, f)``, ``k``/``v`` ``(…, L_k, f)``.

    Same arithmetic as calling ``att`` (scaled dot product per head, then its output projection), with
    broadcasting over the leading dims and keyword arguments of ``scaled_dot_product_attention`` (a boolean
    ``attn_mask`` is True where attending is allowed, the opposite of ``nn.MultiheadAttention``'s).
    """
    h = att.num_heads

    def heads(x: torch.Tensor) -> torch.Tensor:  # (…, L, f) -> (…, h, L, f/h)
        return x.unflatten(-1, (h, -1)).transpose(-3, -2)

    exporting = torch.compiler.is_exporting()
    if exporting:  # symbolic sizes: torch's rules
        lead = torch.broadcast_shapes(q.shape[:-2], k.shape[:-2])
    else:  # the same shape without torch.broadcast_shapes's per-call cost (the shapes are compatible)
        lead = tuple(b if a == 1 else a for a, b in zip(q.shape[:-2], k.shape[:-2], strict=True))
    q, k, v = (x.expand(*lead, *x.shape[-2:]) for x in (q, k, v))
    q, k, v = heads(q), heads(k), heads(v)  # (…, h, L, f/h)
    if exporting and q.dim() != 4:  # ONNX's attention takes one batch dim: fold the others
        mask = sdpa.get("attn_mask")
        if mask is not None:
            sdpa = {**sdpa, "attn_mask": mask.expand(*q.shape[:-1], k.shape[-2]).flatten(0, -4)}
        out = F.scaled_dot_product_attention(q.flatten(0, -4), k.flatten(0, -4), v.flatten(0, -4), **sdpa)
        out = out.unflatten(0, q.shape[:-3])
    else:
        out = F.scaled_dot_product_attention(q, k, v, **sdpa)  # (…, h, L_q, f/h)
    return att.out_proj(out.transpose(-3, -2).flatten(-2))  # (…, L_q, f)


class SMTP(Forecaster):
    """The SMTP network on normalised coordinates.

    ``forward(positions (B, N, T, 2), mask (B, N), embeddings (B, N, T, d) | None) -> (B, N, P, 2)``
    predicted normalised centres (the last position plus :meth:`displacement`). Agents are exchangeable
    (shared weights, masked means and attention), so permuting agents permutes the output. Every input is
    relative to the swarm except with ``swarm_frame="image"``, so the forecast moves with a shift of the
    whole swarm (:attr:`translation_equivariant`).
    """

    def __init__(self, config: SMTPConfig | None = None) -> None:
        super().__init__()
        c = self.config = config or SMTPConfig()
        f = c.f
        # Eq. 2
        self.w_c = nn.Linear(2, f)
        self.w_c_sw = nn.Linear(2, f, bias=False)
        self.w_v = nn.Linear(2, f)
        self.w_v_sw = nn.Linear(2, f, bias=False)
        self.w_e = nn.Linear(c.embed_dim, f)
        self.time_embed = nn.Parameter(torch.zeros(c.history, f))
        nn.init.normal_(self.time_embed, std=0.5)
        # Eq. 3
        self.w_fuse = nn.Linear(2 * f, f)
        # Eq. 4
        self.temporal_att = nn.MultiheadAttention(f, c.heads, batch_first=True)
        self.mlp_t = nn.Sequential(nn.Linear(f, f), nn.SiLU(), nn.Linear(f, f))
        # Eq. 5-6
        self.w_neighbor = nn.Linear(f, f)
        self.w_ne_fuse = nn.Linear(3 * f, f)
        self.w_a = nn.Linear(2 * f, f)
        # Eq. 7
        self.spatial_att = nn.MultiheadAttention(f, c.heads, batch_first=True)
        # Eq. 8-9
        self.conv = CausalDilatedConv(2 * f, c.d_out, c.kernel, c.dilation)
        self.w_res = nn.Linear(2 * f, c.d_out)
        if c.embed_residual:
            self.w_eo = nn.Linear(c.embed_dim, c.d_out, bias=False)
            nn.init.zeros_(self.w_eo.weight)
        # Eq. 10
        self.out_dim = 3 if c.anchor == "cv-gain" else 2
        self.decoder = nn.Sequential(
            nn.Linear(c.d_out * (c.history if c.decode == "flatten" else 1), c.decoder_hidden),
            nn.SiLU(),
            nn.Linear(c.decoder_hidden, c.horizon * self.out_dim),
        )
        if c.anchor in ("cv", "cv-gain", "kalman"):  # start from the constant-velocity / Kalman forecast
            nn.init.zeros_(self.decoder[-1].weight)
            nn.init.zeros_(self.decoder[-1].bias)
        self._fold_cache: tuple[tuple[tuple[int, int], ...], _Folds] | None = None
        self._fold_params: tuple[int, list[nn.Parameter]] | None = None  # (registration count, parameters)

    @property
    def translation_equivariant(self) -> bool:
        return self.config.swarm_frame != "image"

    def displacement(
        self, positions: torch.Tensor, mask: torch.Tensor, embeddings: torch.Tensor | None = None
    ) -> torch.Tensor:
        c = self.config
        b, n, t, _ = positions.shape
        if t != c.history:
            raise ValueError(f"SMTP was built for T={c.history} history frames, got {t}")
        mask = mask.bool()
        pos = positions * mask[:, :, None, None]
        p, v = pos, first_differences(pos)  # (B, N, T, 2) in the model's frame
        if c.swarm_frame == "velocity":
            rot, speed = swarm_velocity_frame(pos, mask, c.speed_floor)
            p = torch.einsum("bij,bntj->bnti", rot, pos) * mask[:, :, None, None]
            v = first_differences(p) / speed[:, None, None, None]
            p = p / (speed * max(t - 1, 1))[:, None, None, None]  # in units of the swarm's history travel
        # Eq. 1: swarm mean position and velocity, (B, 1, T, 2)
        c_sw, v_sw = swarm_mean(p, mask), swarm_mean(v, mask)
        # Eq. 2's inputs: positions relative to the swarm and the swarm's own, (B, N, T, 2) and (B, 1, T, 2)
        ref = c_sw[:, :, :1] if c.swarm_frame != "image" else torch.full_like(c_sw[:, :, :1], 0.5)
        if c.swarm_frame == "velocity":  # already unit-free; asinh bounds the layout of a spread-out swarm
            rel, sw, v_mul = torch.asinh(p - c_sw), c_sw - ref, 1.0
        else:
            rel, sw, v_mul = (p - c_sw) * c.pos_scale, (c_sw - ref) * c.pos_scale, c.vel_scale
        # Eq. 5's neighbours (the ne nearest within radius L at the last history frame) and the sums Eq. 6 needs
        idx, valid = nearest_neighbours(pos[:, :, -1], mask, c.neighbours, c.radius * math.sqrt(2.0))
        dv, vsw = (v - v_sw) * v_mul, (v_sw * v_mul).expand_as(v)  # (B, N, T, 2)
        cnt, sum_dv, sum_drel = self._neighbour_sums(rel, dv, idx, valid)
        x = [rel, dv, sw.expand_as(rel), vsw, cnt * dv, sum_dv, sum_drel, cnt * vsw, cnt.expand(b, n, t, 1)]
        x = torch.cat(x, -1)  # (B, N, T, 17), the layout _REL ... _CNT
        fo = self._folds()  # Eq. 2-3 and 5-6 as affine maps of x
        if embeddings is None:  # E = 0: W_e·0 is its bias
            ee = self.w_e.bias + self.time_embed  # (T, f)
        else:
            ee = self.w_e(embeddings) + self.time_embed  # (B, N, T, f)
        # Eq. 4: temporal-posture attention within each agent (queries E, keys/values M), causal over steps
        q = self._queries(self.temporal_att, fo.tq, ee, fo.m(x[..., :_K_M]) if c.motion_queries else None)
        causal = {"is_causal": c.causal_attention}
        tm = self._attend(self.temporal_att, q, fo.tk(x[..., :_K_M]), fo.tv(x[..., :_K_M]), (0, 1, 2), **causal)
        tm = self.mlp_t(tm)  # (B, N, T, f)
        # Eq. 7: global-local spatial-posture attention across agents per frame (queries E, keys/values A)
        q = self._queries(self.spatial_att, fo.sq, ee, fo.a(x) if c.motion_queries else None)
        pad = mask[:, None, None, None, :]  # (B, 1, 1, 1, N): attend to real agents only
        g = self._attend(self.spatial_att, q, fo.sk(x), fo.sv(x), (0, 2, 1), attn_mask=pad)
        # Eq. 8-9: S = [T(M,E); G(A,E)^T], O_st = W'S + U(S); g is (B, 1, T, f) when its queries are shared
        wr_t, wr_g = self.w_res.weight.split(c.f, 1)
        o = F.linear(tm, wr_t) + F.linear(g, wr_g, self.w_res.bias) + self.conv(tm, g)  # (B, N, T, d_out)
        if c.embed_residual and embeddings is not None:
            o = o + self.w_eo(embeddings)
        # Eq. 10: decode (the last step or all T steps flattened) to P displacements
        z = o[:, :, -1] if c.decode == "last" else o.flatten(2)  # (B, N, d_out) | (B, N, T*d_out)
        raw = self.decoder(z).reshape(b, n, c.horizon, self.out_dim)
        res = raw[..., :2] / c.disp_scale  # (B, N, P, 2) residual in image coordinates
        if c.swarm_frame == "velocity":  # residual in swarm-speed units along the swarm's axes
            res = torch.einsum("bji,bnpj->bnpi", rot, raw[..., :2]) * speed[:, None, None, None]
        if c.anchor == "cv-gain":
            vbar = mean_velocity(pos)  # (B, N, 2)
            steps = torch.cumsum(1 + raw[..., 2], -1)  # (B, N, P)
            return steps[..., None] * vbar[:, :, None] + res
        return anchor_displacement(pos, c.horizon, c.anchor) + res  # (B, N, P, 2)

    def _folds(self) -> _Folds:
        """:meth:`_build_folds` of the current weights; at inference cached until a parameter changes.

        A change is seen through each parameter's storage and version counter, which every in-place update
        through autograd-visible ops bumps (optimiser steps, ``load_state_dict``, ``.to()``, EMA updates). Writes
        that bypass it (``p.data.copy_``, fused optimisers) are not seen: run such a step with grad enabled, or
        set ``model._fold_cache = None``. Parameters created under ``torch.inference_mode`` have no version
        counter, so such a model rebuilds the folds on every call. The list of parameters checked is kept between
        calls and read again whenever any module registers a parameter or a submodule (assigning a new
        ``nn.Parameter`` or layer, ``load_state_dict(assign=True)``; torch's global registration hooks), so a call
        does not walk the module tree.
        """
        if torch.is_grad_enabled():
            return self._build_folds()
        if self._fold_params is None or self._fold_params[0] != _REGISTRATIONS[0]:
            self._fold_params = (_REGISTRATIONS[0], list(self.parameters()))
        try:
            key = tuple((p.data_ptr(), p._version) for p in self._fold_params[1])
        except RuntimeError:  # an inference tensor: no version counter
            return self._build_folds()
        if self._fold_cache is None or self._fold_cache[0] != key:
            self._fold_cache = (key, self._build_folds())
        return self._fold_cache[1]

    def _build_folds(self) -> _Folds:
        """Eq. 2-3 and 5-6 composed into affine maps of the raw inputs (layout ``_REL … _CNT``).

        ``C = W_c rel + W_c_sw sw + b``, ``V = W_v dv + W_v_sw v_sw + b`` (Eq. 2); ``M = W_fuse [C; V]`` (Eq. 3);
        ``Σ_j A_ij = Σ_j W_ne_fuse [V_i; V_j; W_neighbor (C_i - C_j)]`` over the ``cnt_i`` valid neighbours is affine
        in ``cnt_i dv_i``, ``Σ_j dv_j``, ``Σ_j (rel_i - rel_j)`` (the swarm terms cancel in ``C_i - C_j``),
        ``cnt_i v_sw`` and ``cnt_i`` (Eq. 5); ``A = W_a [V; Σ_j A_ij] + C`` (Eq. 6).
        """
        f = self.config.f
        wc, wv = self.w_c.weight.T, self.w_v.weight.T  # (2, f)
        cc = Affine.rows(_K_A, self.w_c.bias, [(_REL, wc), (_SW, self.w_c_sw.weight.T)])
        vv = Affine.rows(_K_A, self.w_v.bias, [(_DV, wv), (_VSW, self.w_v_sw.weight.T)])
        wf_c, wf_v = self.w_fuse.weight.split(f, 1)
        m = cc.then(wf_c) + vv.then(wf_v, self.w_fuse.bias)
        m = Affine(m.a[:_K_M], m.b)
        w1, w2, w3 = self.w_ne_fuse.weight.split(f, 1)
        per_neighbour = F.linear(self.w_v.bias, w1 + w2) + F.linear(self.w_neighbor.bias, w3, self.w_ne_fuse.bias)
        pairs = Affine.rows(_K_A, torch.zeros_like(self.w_a.bias), [
            (_CNT_DV, F.linear(wv, w1)),
            (_SUM_DV, F.linear(wv, w2)),
            (_SUM_DREL, F.linear(F.linear(wc, self.w_neighbor.weight), w3)),
            (_CNT_VSW, F.linear(self.w_v_sw.weight.T, w1 + w2)),
            (_CNT, per_neighbour[None]),
        ])  # fmt: skip
        wa_v, wa_i = self.w_a.weight.split(f, 1)
        a = vv.then(wa_v) + pairs.then(wa_i, self.w_a.bias) + cc
        tq, tk, tv = self._projections(self.temporal_att)
        sq, sk, sv = self._projections(self.spatial_att)
        e0 = self.w_e.bias + self.time_embed  # (T, f): E = 0
        return _Folds(m, a, m.then(*tk), m.then(*tv), a.then(*sk), a.then(*sv), F.linear(e0, *tq), F.linear(e0, *sq))

    def _projections(self, att: nn.MultiheadAttention) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """``att``'s query, key and value projections as ``(weight, bias)`` pairs."""
        return list(zip(att.in_proj_weight.split(self.config.f), att.in_proj_bias.split(self.config.f), strict=True))

    def _queries(
        self, att: nn.MultiheadAttention, shared: torch.Tensor, ee: torch.Tensor, motion: torch.Tensor | None
    ) -> torch.Tensor:
        """Eq. 4 / 7 queries ``W_q (E [+ motion]) + b_q``: ``(1, 1, T, f)``, the folded ``shared`` ones, when E = 0
        and the queries are the paper's (the same for every agent), else ``(B, N, T, f)``."""
        if motion is None and ee.dim() == 2:
            return shared[None, None]
        wq, bq = self._projections(att)[0]
        return F.linear(ee if motion is None else ee + motion, wq, bq)

    def _attend(
        self,
        att: nn.MultiheadAttention,
        q: torch.Tensor,
        k: torch.Tensor,
        v: torch.Tensor,
        dims: tuple[int, int, int],
        **sdpa: Any,
    ) -> torch.Tensor:
        """Eq. 4 / 7 attention of projected ``q`` ``(B|1, N|1, T, f)`` over ``k``, ``v`` ``(B, N, T, f)``.

        ``dims`` permutes ``(B, N, T)`` into (batch, batch, sequence): ``(0, 1, 2)`` attends over time within
        each agent, ``(0, 2, 1)`` over agents within each frame. Returns ``(B, N|1, T, f)``.
        """
        perm = (*dims, 3)
        out = attention(att, q.permute(perm), k.permute(perm), v.permute(perm), **sdpa)
        return out.permute(perm)  # the permutation is its own inverse

    @staticmethod
    def _neighbour_sums(
        rel: torch.Tensor, dv: torch.Tensor, idx: torch.Tensor, valid: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Eq. 5's per-agent neighbour terms: ``cnt_i`` ``(B, N, 1, 1)``, ``Σ_j dv_j`` and ``Σ_j (rel_i - rel_j)``
        ``(B, N, T, 2)`` over the valid neighbours ``idx`` ``(B, N, k)``."""
        b, n, t, _ = rel.shape
        w = valid.to(rel.dtype)
        cnt = w.sum(-1)[:, :, None, None]
        if not idx.shape[-1]:  # a single agent has no neighbours
            return cnt, torch.zeros_like(dv), torch.zeros_like(rel)
        flat = idx.reshape(b, -1)[:, :, None, None].expand(-1, -1, t, 2)  # (B, N*k, T, 2)
        w = w[..., None, None]  # (B, N, k, 1, 1)
        sum_dv = (dv.gather(1, flat).reshape(b, n, -1, t, 2) * w).sum(2)
        sum_drel = cnt * rel - (rel.gather(1, flat).reshape(b, n, -1, t, 2) * w).sum(2)
        return cnt, sum_dv, sum_drel


def motion_loss(
    pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor, weight: torch.Tensor | None = None
) -> torch.Tensor:
    """Eq. 11: mean Euclidean error over the scored agents and the P steps.

    Args:
        pred, target: ``(B, N, P, 2)``.
        mask: ``(B, N)`` agents with a ground-truth future.
        weight: optional ``(B,)`` sample weights (training's per-sequence balance); the sum is still divided
            by the number of scored agent-steps, so weights with mean 1 keep the loss's scale.
    """
    err = torch.linalg.vector_norm(pred - target, dim=-1)  # (B, N, P)
    w = mask.to(err.dtype)[..., None].expand_as(err)
    sample = w if weight is None else w * weight.to(err.dtype)[:, None, None]
    return (err * sample).sum() / w.sum().clamp(min=1.0)
