"""Training SMTP / EqMotion on forecast windows of MOT ground truth (Eq. 11 loss).

Every window group of the training sequences (the forecast protocol of
:mod:`sctmot.motion.windows`, every start frame t, i.e. every time offset) is one sample: the whole
swarm context with the scored agents' P-step futures. Augmentations respect image geometry, in
normalised coordinates: horizontal flip ``x -> 1 - x`` and a zoom ``c + s (x - c)`` about a random
centre (a camera zoom: it scales positions and velocities alike). With ``reverse`` (default) every
training sequence is also used played backwards (time reversal: a path flown the other way is as
plausible a flight), which doubles the windows; validation never is. ``duplicate`` is the fraction of
samples given the frame repeats of a frame-rate conversion (:func:`duplicate_frames`); ``jitter`` > 0 adds
detector-like noise to the training histories (:func:`jitter_history`); ``pan`` > 0 adds a camera pan at a
constant rate to whole windows (:func:`camera_pan`). A validation split by sequence
drives early stopping and the choice of the written epoch (``select``); a checkpoint after every epoch
makes an interrupted run resumable (``resume=True`` continues from ``<out>.ckpt``, which holds the random states
of the data order and the augmentations too, so the resumed run ends with the uninterrupted run's weights); the
best epoch's weights are written to ``out``.
Validation and the written weights use an exponential moving average of the weights
(``ema_decay`` ramped in over ``ema_tau`` steps; ``ema_decay=0`` disables it).

Batches group windows of similar swarm size (less padding); the batch order is shuffled.

Recordings differ by an order of magnitude in how hard they are (UAVSwarm-59's swarm stops, and cv misses it by
50 px; UAVSwarm-05's by 1 px), and with Eq. 11 over all windows the few hardest ones set the model's habits.
``balance`` = p > 0 weights every window of a sequence by ``(cv ADE of that sequence)^-p`` (mean weight 1),
p = 1 giving every recording the same say relative to its difficulty. ``select="sequence"`` picks the
epoch by the mean over validation sequences of ``ADE(model) / ADE(cv)`` instead of the ADE over all windows,
for the same reason: with ``"ade"``, the one validation sequence where the swarm stops decides.

Example:
    >>> cfg = TrainMotionConfig(predictor="eqmotion", epochs=2)
    >>> cfg.history, cfg.horizon
    (8, 12)
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Callable, Iterable
from collections.abc import Sequence as SequenceABC
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch

from sctmot.config import check_pairs, check_ranges, from_dict, load_config, parse_overrides, with_overrides
from sctmot.errors import SctmotError
from sctmot.io import MotTable, Sequence
from sctmot.models.smtp import motion_loss
from sctmot.motion.base import PREDICTORS
from sctmot.motion.geometry import anchor_forecast, mean_velocity, swarm_mean
from sctmot.motion.learned import LearnedModel, save_model
from sctmot.motion.windows import WindowGroup, extract_windows, pad_groups
from sctmot.train.engine import (
    MAX_BATCH,
    MAX_EPOCHS,
    MAX_MINUTES,
    ModelEMA,
    checkpoint_path,
    load_checkpoint,
    load_states,
    restore_rng_state,
    rng_state,
    save_checkpoint,
    warmup_cosine,
)


@dataclass
class TrainMotionConfig:
    """Hyperparameters of ``sctmot train motion`` (``model`` overrides the model config's fields)."""

    predictor: str = "smtp"
    history: int = 8
    horizon: int = 12
    epochs: int = 40
    batch_size: int = 32
    lr: float = 1e-3
    weight_decay: float = 1e-4
    warmup_steps: int = 100
    grad_clip: float = 1.0
    patience: int = 6
    ema_decay: float = 0.999
    ema_tau: float = 200.0
    max_minutes: float = 0.0
    val_fraction: float = 0.15
    flip: bool = True
    reverse: bool = True
    duplicate: float = 0.5
    jitter: float = 0.0
    pan: float = 0.0
    zoom: tuple[float, float] = (0.8, 1.25)
    balance: float = 0.0
    select: str = "ade"
    keep_epochs: bool = False
    seed: int = 0
    model: dict[str, Any] = field(default_factory=dict)

    #: Intervals of the numeric fields (:func:`sctmot.config.check_ranges`; other floats finite, ints >= 0).
    RANGES: ClassVar[dict[str, str]] = {
        "history": "[1, 1000]",  # T and P, bounded as the tracker's window (MAX_WINDOW)
        "horizon": "[1, 1000]",
        "epochs": f"[1, {MAX_EPOCHS}]",
        "batch_size": f"[1, {MAX_BATCH}]",
        "lr": "(0, 10]",  # above 10 is a typo (and 1e308 overflows float32)
        "weight_decay": "[0, inf)",
        "grad_clip": "(0, inf]",  # inf: the norm measured, not clipped
        "patience": f"[1, {MAX_EPOCHS}]",
        "ema_decay": "[0, 1)",
        "ema_tau": "(0, inf)",
        "max_minutes": f"[0, {MAX_MINUTES}]",
        "val_fraction": "[0, 1)",
        "duplicate": "[0, 1]",
        "jitter": "[0, inf)",
        "pan": "[0, inf)",
        "zoom": "(0, inf)",
        "balance": "[0, inf)",
        "seed": "[0, 4294967295]",  # numpy's seed range (2**64 overflowed)
    }

    def __post_init__(self) -> None:
        check_ranges(self, "train motion config", self.RANGES)
        check_pairs(self, "train motion config", ["zoom"])
        self.model_config()  # the model's settings, checked with the recipe

    def model_config(self) -> Any:
        """The config dataclass of the model trained (``predictor``'s, from ``model``, ``history``, ``horizon``)."""
        spec = PREDICTORS.get(self.predictor)
        if not isinstance(spec, LearnedModel):
            raise SctmotError(f"predictor {self.predictor!r} is not a learned motion model; known: smtp, eqmotion")
        fields = {**self.model, "history": self.history, "horizon": self.horizon}
        return from_dict(spec.config, fields, "train motion config: model")


def recipe_config(
    recipe: str | Path | None, fields: dict[str, Any] | None = None, model: Iterable[str] = ()
) -> TrainMotionConfig:
    """A :class:`TrainMotionConfig` from a recipe (YAML path or bundled name, e.g. ``train-motion-smtp``), then
    ``fields`` overrides (typed, unknown names an error) and ``KEY=VALUE`` items merged into its ``model`` dict.

    Example:
        >>> cfg = recipe_config("train-motion-smtp", {"epochs": 2}, ["anchor=cv"])
        >>> cfg.epochs, cfg.lr, cfg.model
        (2, 0.0005, {'decode': 'flatten', 'anchor': 'cv'})
    """
    cfg = with_overrides(load_config(TrainMotionConfig, recipe), dict(fields or {}), "train motion options")
    extra = parse_overrides(list(model), "--model")
    return dataclasses.replace(cfg, model={**cfg.model, **extra}) if extra else cfg


@dataclass
class WindowTensors:
    """Window groups as padded normalised tensors.

    Attributes:
        positions: ``(G, N, T, 2)`` normalised history centres.
        target: ``(G, N, P, 2)`` normalised future centres.
        sizes: ``(G, N, T, 2)`` normalised history box sizes (for the jitter augmentation).
        mask: ``(G, N)`` real agents; ``target_mask`` ``(G, N)`` scored agents.
        scale: ``(G, 2)`` image width/height (pixels per normalised unit).
        count: ``(G,)`` agents per group (for size-bucketed batches).
        seq: ``(G,)`` index of the sequence each group comes from.
        weight: ``(G,)`` loss weight of each group (ones unless :func:`balance_weights` set them).
    """

    positions: torch.Tensor
    target: torch.Tensor
    sizes: torch.Tensor
    mask: torch.Tensor
    target_mask: torch.Tensor
    scale: torch.Tensor
    count: np.ndarray
    seq: np.ndarray
    weight: torch.Tensor

    @classmethod
    def from_groups(cls, groups: list[WindowGroup], seq: np.ndarray | None = None) -> WindowTensors:
        """Pad ``groups``; ``seq`` (``(G,)``) names their sequences (all 0 when omitted)."""
        if not groups:
            raise SctmotError("no forecast window in the training data (need T+P consecutive observed frames)")
        arr = pad_groups(groups)
        scale = arr["image_size"][:, None, None, :]
        return cls(
            positions=torch.tensor(arr["positions"] / scale, dtype=torch.float32),
            target=torch.tensor(arr["target"] / scale, dtype=torch.float32),
            sizes=torch.tensor(arr["sizes"] / scale, dtype=torch.float32),
            mask=torch.tensor(arr["mask"]),
            target_mask=torch.tensor(arr["target_mask"]),
            scale=torch.tensor(arr["image_size"], dtype=torch.float32),
            count=np.array([len(g.ids) for g in groups]),
            seq=np.zeros(len(groups), int) if seq is None else np.asarray(seq),
            weight=torch.ones(len(groups)),
        )

    @classmethod
    def from_sequences(
        cls, seqs: SequenceABC[Sequence], history: int, horizon: int, reverse: bool = False
    ) -> WindowTensors:
        """Every window group of ``seqs`` (:func:`load_windows`) with its sequence index."""
        groups, seq = [], []
        for i, s in enumerate(seqs):
            g = load_windows([s], history, horizon, reverse)
            groups += g
            seq += [i] * len(g)
        return cls.from_groups(groups, np.array(seq, int))

    def __len__(self) -> int:
        return len(self.count)

    def batches(self, batch_size: int, rng: np.random.Generator | None) -> list[np.ndarray]:
        """Index batches of similar swarm size; shuffled (order and members) when ``rng`` is given."""
        jitter = rng.random(len(self)) if rng is not None else np.zeros(len(self))
        order = np.lexsort((jitter, self.count))
        out = [order[s : s + batch_size] for s in range(0, len(order), batch_size)]
        if rng is not None:
            rng.shuffle(out)
        return out

    def batch(self, idx: np.ndarray) -> tuple[torch.Tensor, ...]:
        """``(positions, target, sizes, mask, target_mask, scale)`` of one batch, cropped to its largest swarm."""
        n = int(self.count[idx].max())
        t = torch.as_tensor(idx)
        return (
            self.positions[t, :n],
            self.target[t, :n],
            self.sizes[t, :n],
            self.mask[t, :n],
            self.target_mask[t, :n],
            self.scale[t],
        )


def reverse_time(gt: MotTable, seq_length: int) -> MotTable:
    """The sequence played backwards: frame ``f`` becomes ``L + 1 - f`` (``L`` the last frame)."""
    last = max(int(seq_length), int(gt.frame.max()) if len(gt) else 0)
    return dataclasses.replace(gt, frame=last + 1 - gt.frame, _index=None)


def load_windows(seqs: SequenceABC[Sequence], history: int, horizon: int, reverse: bool = False) -> list[WindowGroup]:
    """All window groups of ``seqs``; with ``reverse`` also those of every sequence played backwards."""
    groups: list[WindowGroup] = []
    for s in seqs:
        gt = s.load_gt()
        groups.extend(extract_windows(gt, s.info, history, horizon))
        if reverse:
            groups.extend(extract_windows(reverse_time(gt, s.info.seq_length), s.info, history, horizon))
    return groups


def sequence_cv_ade(data: WindowTensors) -> np.ndarray:
    """``(S,)`` mean-velocity cv's ADE per sequence index, in normalised units (NaN: no scored window)."""
    cv = anchor_forecast(data.positions, data.target.shape[2], "cv")
    err = torch.linalg.vector_norm(cv - data.target, dim=-1).mean(-1)  # (G, N)
    tm = data.target_mask.float()
    per_group = (err * tm).sum(1).numpy(), tm.sum(1).numpy()
    n_seq = int(data.seq.max()) + 1
    tot, cnt = np.bincount(data.seq, per_group[0], n_seq), np.bincount(data.seq, per_group[1], n_seq)
    with np.errstate(invalid="ignore", divide="ignore"):
        return tot / cnt


def balance_weights(data: WindowTensors, power: float) -> torch.Tensor:
    """``(G,)`` loss weights ``(cv ADE of the group's sequence)^-power``, scaled to mean 1 over scored windows.

    Example:
        >>> import torch
        >>> w = torch.tensor([1.0, 1.0, 4.0]) ** -1.0  # the weights of three groups with cv ADE 1, 1, 4
        >>> [round(float(x), 3) for x in w / w.mean()]
        [1.333, 1.333, 0.333]
    """
    ade = sequence_cv_ade(data)
    floor = np.nanmedian(ade) * 0.1  # a recording where nothing moves must not take all the weight
    w = np.maximum(np.nan_to_num(ade, nan=1.0), floor)[data.seq] ** -power
    scored = data.target_mask.sum(1).numpy()
    w = w * scored.sum() / max((w * scored).sum(), 1e-12)
    return torch.tensor(w, dtype=torch.float32)


def split_by_sequence(seqs: SequenceABC[Sequence], val_fraction: float, seed: int) -> tuple[list, list]:
    """Deterministic train/validation split by sequence (at least one of each when possible)."""
    seqs = list(seqs)
    if len(seqs) < 2 or val_fraction <= 0:
        return seqs, []
    order = np.random.default_rng(seed).permutation(len(seqs))
    n_val = min(len(seqs) - 1, max(1, round(val_fraction * len(seqs))))
    val = {int(i) for i in order[:n_val]}
    return [s for i, s in enumerate(seqs) if i not in val], [s for i, s in enumerate(seqs) if i in val]


def augment(pos: torch.Tensor, tgt: torch.Tensor, cfg: TrainMotionConfig, gen: torch.Generator) -> tuple:
    """Horizontal flip and zoom about a random centre, per sample, in normalised coordinates."""
    b = pos.shape[0]
    if cfg.flip:
        pos, tgt = flip_x(pos, tgt, torch.rand(b, generator=gen) < 0.5)
    return zoom(pos, tgt, cfg.zoom, gen)


def zoom(
    pos: torch.Tensor, tgt: torch.Tensor, scales: tuple[float, float], gen: torch.Generator
) -> tuple[torch.Tensor, torch.Tensor]:
    """Camera zoom ``c + s (x - c)`` about a random centre per sample, ``s`` log-uniform in ``scales``."""
    lo, hi = scales
    if hi <= lo:
        return pos, tgt
    b = pos.shape[0]
    s = torch.exp(torch.empty(b, 1, 1, 1).uniform_(math.log(lo), math.log(hi), generator=gen))
    c = torch.rand(b, 1, 1, 2, generator=gen)
    return c + s * (pos - c), c + s * (tgt - c)


def flip_x(pos: torch.Tensor, tgt: torch.Tensor, flip: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Horizontal flip ``x -> 1 - x`` of the samples where ``flip`` ``(B,)`` is True (normalised coordinates)."""
    sign = torch.ones(pos.shape[0], 1, 1, 2)
    sign[flip, ..., 0] = -1.0
    offset = torch.zeros(pos.shape[0], 1, 1, 2)
    offset[flip, ..., 0] = 1.0
    return pos * sign + offset, tgt * sign + offset


def duplicate_frames(
    pos: torch.Tensor, tgt: torch.Tensor, prob: float, gen: torch.Generator
) -> tuple[torch.Tensor, torch.Tensor]:
    """Frame-rate-conversion augmentation: a fraction ``prob`` of the samples get every q-th frame
    repeated (q = 5 or 6, random phase) for the whole swarm, as a 25/24 -> 30 fps conversion does.

    Half the UAVSwarm sequences show this (all UAVs hold still for exactly one frame every 5 or 6
    frames); a model trained without it mistakes such a frame at the end of the history for a
    stopping swarm. The window ``[history; target]`` is resampled at the source indices
    ``src(j) = j - floor((j + phase) / q)``, so it spans fewer source frames but keeps its length.

    Args:
        pos: ``(B, N, T, 2)`` histories; tgt: ``(B, N, P, 2)`` futures.
        prob: fraction of samples converted.
        gen: random generator.
    """
    if prob <= 0:
        return pos, tgt
    b, _, t, _ = pos.shape
    run = torch.cat([pos, tgt], 2)  # (B, N, T+P, 2)
    j = torch.arange(run.shape[2])
    q = 5 + (torch.rand(b, generator=gen) < 0.5).long()  # (B,)
    phase = (torch.rand(b, generator=gen) * q).long().clamp(max=q - 1)
    src = j[None] - torch.div(j[None] + phase[:, None], q[:, None], rounding_mode="floor")  # (B, T+P)
    src = torch.where((torch.rand(b, generator=gen) < prob)[:, None], src, j[None])
    out = run.gather(2, src[:, None, :, None].expand(-1, run.shape[1], -1, 2))
    return out[:, :, :t], out[:, :, t:]


def jitter_history(pos: torch.Tensor, sizes: torch.Tensor, jitter: float, gen: torch.Generator) -> torch.Tensor:
    """Detector-like noise on the history only: half the samples get ``c + N(0, σ) · (w, h)`` per frame
    with ``σ ~ U(0, jitter)`` per sample (the target stays the clean future), so the model learns to
    forecast from the jittery tracklets a tracker feeds it. ``pos``/``sizes``: ``(B, N, T, 2)``."""
    if jitter <= 0:
        return pos
    b = pos.shape[0]
    sigma = torch.rand(b, 1, 1, 1, generator=gen) * jitter * (torch.rand(b, 1, 1, 1, generator=gen) < 0.5)
    return pos + torch.randn(pos.shape, generator=gen) * sigma * sizes


def camera_pan(
    pos: torch.Tensor, tgt: torch.Tensor, mask: torch.Tensor, pan: float, gen: torch.Generator
) -> tuple[torch.Tensor, torch.Tensor]:
    """Camera-pan augmentation: half the samples get one velocity ``v_b`` added to every agent over the whole
    window (history and future), ``c_j + (j - T + 1) v_b``, so the image moves as under a camera panning at a
    constant rate. ``|v_b| = s |v̄_sw|`` with ``s ~ U(0, pan)`` and a uniform direction (``v̄_sw`` the swarm
    mean velocity, Eq. 1, of the history), so hovering swarms stay put.

    On UAVSwarm most of a forecast's error in the swarms that fly together is shared by all agents (the
    camera's or the swarm's own change of course; ``benchmarks/motion_data_analysis.py``), and recordings
    differ in it; adding pans teaches the model that the common motion does not tell how each agent will
    turn. A linear extrapolation whose weights sum to one per step (cv, the Kalman anchor) moves with the
    pan exactly, so only what the model adds to its anchor has to learn the invariance.

    Args:
        pos: ``(B, N, T, 2)`` histories; tgt: ``(B, N, P, 2)`` futures; mask: ``(B, N)`` real agents.
        pan: largest pan speed in units of the swarm's speed (0: off).
        gen: random generator.
    """
    if pan <= 0:
        return pos, tgt
    b, _, t, _ = pos.shape
    speed = torch.linalg.vector_norm(swarm_mean(mean_velocity(pos)[:, :, None], mask)[:, 0, 0], dim=-1)  # (B,)
    on = (torch.rand(b, generator=gen) < 0.5).to(pos.dtype)
    mag = torch.rand(b, generator=gen) * pan * speed * on  # (B,)
    ang = torch.rand(b, generator=gen) * 2 * math.pi
    v = torch.stack([ang.cos(), ang.sin()], -1) * mag[:, None]  # (B, 2)
    j = torch.arange(t + tgt.shape[2], dtype=pos.dtype) - (t - 1)  # frames relative to the last history frame
    shift = j[None, None, :, None] * v[:, None, None, :] * mask[:, :, None, None].to(pos.dtype)  # (B, N, T+P, 2)
    return pos + shift[:, :, :t], tgt + shift[:, :, t:]


@torch.no_grad()
def evaluate_model(
    model: torch.nn.Module,
    data: WindowTensors,
    batch_size: int = 128,
    embed: Callable[[np.ndarray, int], torch.Tensor | None] | None = None,
) -> dict[str, float]:
    """Validation loss (Eq. 11, normalised units), ADE/FDE in pixels of ``model`` and of mean-velocity cv, and
    ``seq_ratio``: the mean over sequences of the model's ADE divided by cv's. ``embed(idx, n)`` gives the
    appearance input E ``(B, n, T, d)`` of a batch (``n`` its agents; default E = 0)."""
    model.eval()
    tot = {"loss": 0.0, "ade_px": 0.0, "fde_px": 0.0, "cv_ade_px": 0.0, "cv_fde_px": 0.0}
    n_seq = int(data.seq.max()) + 1
    seq_ade = {"": np.zeros(n_seq), "cv_": np.zeros(n_seq)}
    n_agents = 0
    for idx in data.batches(batch_size, None):
        pos, tgt, _, mask, tmask, scale = data.batch(idx)
        pred = model(pos, mask) if embed is None else model(pos, mask, embed(idx, pos.shape[1]))
        k = int(tmask.sum())
        tot["loss"] += float(motion_loss(pred, tgt, tmask)) * k
        cv = anchor_forecast(pos, tgt.shape[2], "cv")
        seq = np.repeat(data.seq[idx], tmask.sum(1).numpy())  # (k,) sequence of each scored agent
        for name, p in (("", pred), ("cv_", cv)):
            err = torch.linalg.vector_norm((p - tgt) * scale[:, None, None, :], dim=-1)[tmask]  # (k, P)
            tot[name + "ade_px"] += float(err.mean(1).sum())
            tot[name + "fde_px"] += float(err[:, -1].sum())
            seq_ade[name] += np.bincount(seq, err.mean(1).numpy(), n_seq)
        n_agents += k
    out = {k: v / max(n_agents, 1) for k, v in tot.items()}
    seen = seq_ade["cv_"] > 0
    out["seq_ratio"] = float(np.mean(seq_ade[""][seen] / seq_ade["cv_"][seen])) if seen.any() else math.nan
    return out


def train_motion(
    train_seqs: SequenceABC[Sequence],
    out: str | Path,
    cfg: TrainMotionConfig | None = None,
    val_seqs: SequenceABC[Sequence] | None = None,
    resume: bool = False,
    progress: bool = True,
    extra: dict[str, Any] | None = None,
    log: Any = print,
) -> dict[str, Any]:
    """Train a learned motion model and write the best weights to ``out``.

    Args:
        train_seqs: sequences to train on (a validation part is split off by sequence unless
            ``val_seqs`` is given).
        out: output ``.safetensors`` path; the checkpoint is ``<out>.ckpt``.
        cfg: hyperparameters.
        val_seqs: explicit validation sequences.
        resume: continue from ``<out>.ckpt`` when it exists.
        progress: tqdm bar per epoch.
        extra: metadata stored with the weights (e.g. the training command).
        log: callable for one-line epoch summaries.

    Returns:
        Summary dict (epochs run, best epoch, best validation metrics).
    """
    from tqdm import tqdm

    cfg = cfg or TrainMotionConfig()
    spec = PREDICTORS.get(cfg.predictor)
    model_cfg = cfg.model_config()
    torch.manual_seed(cfg.seed)
    model = spec.build(model_cfg)
    out = Path(out)
    ckpt = checkpoint_path(out)
    c = _read_checkpoint(ckpt, cfg.predictor) if resume else None  # a bad file fails before the data is read
    if c is not None:
        load_states(ckpt, {"model": (model, c["model"])})
    if val_seqs is None:
        train_seqs, val_seqs = split_by_sequence(train_seqs, cfg.val_fraction, cfg.seed)
    if cfg.select not in ("ade", "sequence"):
        raise SctmotError(f"select={cfg.select!r}: use 'ade' or 'sequence'")
    train = WindowTensors.from_sequences(train_seqs, cfg.history, cfg.horizon, cfg.reverse)
    if cfg.balance > 0:
        train.weight = balance_weights(train, cfg.balance)
    val = WindowTensors.from_sequences(val_seqs, cfg.history, cfg.horizon) if val_seqs else train
    log(
        f"train: {len(train_seqs)} sequences, {len(train)} window groups, {int(train.target_mask.sum())} windows; "
        f"val: {len(val_seqs)} sequences, {int(val.target_mask.sum())} windows"
    )
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    steps_per_epoch = math.ceil(len(train) / cfg.batch_size)
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda it: warmup_cosine(it, cfg.epochs * steps_per_epoch, cfg.warmup_steps)
    )
    ema = ModelEMA(model, cfg.ema_decay, cfg.ema_tau) if cfg.ema_decay > 0 else None
    state = {"epoch": 0, "best": math.inf, "best_epoch": 0, "bad": 0, "history": []}
    gen = torch.Generator().manual_seed(cfg.seed)  # the augmentations' draws
    rng = np.random.default_rng(cfg.seed)  # the batch order
    if c is not None:
        pairs = {"optimiser": (opt, c["opt"]), "scheduler": (sched, c["sched"])}
        if ema is not None:
            if "ema" not in c:
                raise SctmotError(f"{ckpt}: written without the weight EMA (ema_decay=0); resume with the same recipe")
            pairs["ema"] = (ema.ema, c["ema"])
        load_states(ckpt, pairs)
        state = c["state"]
        if ema is not None:
            ema.updates = state["ema_updates"]
        if "rng" in c:
            restore_rng_state(c["rng"], {"order": rng}, {"augment": gen})
        else:  # written before the checkpoints held them: continue on the draws of the old resume rule
            warnings.warn(f"{ckpt} holds no random states (an older version wrote it): resume is not exact, the "
                          "epochs after it differ from an uninterrupted run's", stacklevel=2)  # fmt: skip
            gen.manual_seed(cfg.seed + state["epoch"])
            rng = np.random.default_rng(cfg.seed + state["epoch"])
        log(f"resumed from {ckpt} at epoch {state['epoch']}")
    start = time.monotonic()
    while state["epoch"] < cfg.epochs and state["bad"] < cfg.patience:
        model.train()
        bar = tqdm(train.batches(cfg.batch_size, rng), desc=f"epoch {state['epoch'] + 1}", disable=not progress)
        run = 0.0
        for i, idx in enumerate(bar):
            pos, tgt, sizes, mask, tmask, _ = train.batch(idx)
            weight = train.weight[torch.as_tensor(idx)]  # (B,)
            pos, tgt = camera_pan(pos, tgt, mask, cfg.pan, gen)
            pos, tgt = duplicate_frames(pos, tgt, cfg.duplicate, gen)
            pos = jitter_history(pos, sizes, cfg.jitter, gen)
            pos, tgt = augment(pos, tgt, cfg, gen)
            loss = motion_loss(model(pos, mask), tgt, tmask, weight) * 100  # % of the image size
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
            opt.step()
            sched.step()
            if ema is not None:
                ema.update(model)
            run = loss.item() if i == 0 else 0.95 * run + 0.05 * loss.item()
            bar.set_postfix(loss=f"{run:.3f}")
        final = ema.ema if ema is not None else model
        metrics = evaluate_model(final, val)
        state["epoch"] += 1
        state["history"].append({"epoch": state["epoch"], "train_loss": run, **metrics})
        score = metrics["ade_px"] if cfg.select == "ade" else metrics["seq_ratio"]
        improved = score < state["best"]
        info = {**(extra or {}), "epoch": state["epoch"], "val": metrics, "train_config": _plain(cfg)}
        if cfg.keep_epochs:
            save_model(final, cfg.predictor, out.with_name(f"{out.stem}.epoch{state['epoch']}{out.suffix}"), info)
        if improved:
            state.update(best=score, best_epoch=state["epoch"], bad=0)
            save_model(final, cfg.predictor, out, info)
        else:
            state["bad"] += 1
        log(
            f"epoch {state['epoch']}: train {run:.4f}  val ADE {metrics['ade_px']:.3f}px FDE {metrics['fde_px']:.3f}px"
            f"  (cv {metrics['cv_ade_px']:.3f}/{metrics['cv_fde_px']:.3f})  per-sequence ratio to cv "
            f"{metrics['seq_ratio']:.4f}{'  *' if improved else ''}"
        )
        if ema is not None:
            state["ema_updates"] = ema.updates
        blob = {"trainer": "motion", "predictor": cfg.predictor, "model": model.state_dict(), "opt": opt.state_dict(),
                "sched": sched.state_dict(), "state": state,
                "rng": rng_state({"order": rng}, {"augment": gen})}  # fmt: skip
        save_checkpoint(ckpt, {**blob, **({"ema": ema.ema.state_dict()} if ema is not None else {})})
        if cfg.max_minutes and (time.monotonic() - start) / 60 > cfg.max_minutes:
            log(f"stopping: time budget of {cfg.max_minutes} min reached")
            break
    return {
        "epochs": state["epoch"],
        "best_epoch": state["best_epoch"],
        "best_val_ade_px": next((h["ade_px"] for h in state["history"] if h["epoch"] == state["best_epoch"]), math.inf),
        "history": state["history"],
    }


def _read_checkpoint(ckpt: Path, predictor: str) -> dict[str, Any] | None:
    """The checkpoint ``ckpt`` of a motion run of ``predictor`` (``None`` when there is none), checked."""
    if not ckpt.is_file():
        return None
    c = load_checkpoint(ckpt, "motion", ("model", "opt", "sched", "state"))
    if c.get("predictor", predictor) != predictor:
        raise SctmotError(f"{ckpt}: was written for predictor {c['predictor']}, not {predictor}; resume with "
                          f"--predictor {c['predictor']}, or delete it or run without --resume")  # fmt: skip
    return c


def _plain(cfg: TrainMotionConfig) -> dict[str, Any]:
    from sctmot.config import to_dict

    return to_dict(cfg)
