"""Stage 2 (paper Sec. IV-B): SMTP with appearance queries E, trained with L_assoc = L_motion + L_asso.

The detector stays frozen. SMTP's queries (Eq. 4 and 7) come from the appearance branch's part embeddings of
each agent at each history frame: ``E[b, n, τ]`` is the concatenation of the ``n`` part vectors of the crop of
agent n at history frame τ (``parts · dim`` = SMTP's ``embed_dim``), zero where the agent has no crop. The
paper's argument is that a UAV's posture (its tilt, rendered by SynthSwarm from the acceleration) foretells its
motion; whether it does here is measured against the same fine-tuning with E = 0 (``use_embeddings=False``,
the control) by ``benchmarks/smtp_appearance.py``.

Data: the forecast windows of :mod:`sctmot.motion.windows` of sequences with images, and the crops of every gt box
cut once per sequence (:func:`~sctmot.eval.association.crop_sequence`, boxes jittered like a detector's). Training
starts from trained weights: SMTP from ``smtp`` (its ``W_e`` zeroed when that file was trained with E = 0, so step
0 gives exactly its forecasts and E enters as a learned correction) and the branch from ``appearance``. With
``train_appearance`` (the paper's joint stage) the branch is trained too, by L_motion through E and by L_asso on
clips of T' frames of the same sequences (:func:`~sctmot.models.appearance.association_loss`); without it the
branch is frozen and its embeddings are computed once. Augmentations: horizontal flip (the crops flipped with the
positions) and zoom (crops are box-normalised, so they do not change); no time reversal (a fixed wing's nose
points along its velocity, so a reversed clip would show it flying backwards) and no repeated frames.

The written SMTP file's metadata holds ``embeddings: true`` and the appearance weights it was trained with; with
``train_appearance`` the branch is written next to it (``<out stem>-appearance.safetensors``). A checkpoint after
every epoch makes a run resumable; the epoch with the lowest validation ADE is written.

Example (a few steps on a tiny rendered clip, with freshly initialised models):
    >>> import tempfile, pathlib
    >>> from sctmot.sim import simulate_dataset
    >>> from sctmot.io.mot import discover_sequences
    >>> root = pathlib.Path(tempfile.mkdtemp())
    >>> _ = simulate_dataset(root, "mini", seed=3, sequences=1, frames=40)
    >>> seqs = discover_sequences(root)
    >>> cfg = TrainAssocConfig(smtp="", appearance="", epochs=1, steps_per_epoch=2, batch_size=2, clip=6,
    ...                        model={"f": 16, "heads": 2, "d_out": 16, "decoder_hidden": 16}, app_model={"dim": 4})
    >>> summary = train_assoc(seqs, root / "smtp-e.safetensors", cfg, val_seqs=seqs, progress=False, log=None)
    >>> summary["epochs"], summary["best_val_ade_px"] > 0
    (1, True)
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from collections.abc import Sequence as SequenceABC
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch

from sctmot.config import check_pairs, check_ranges, from_dict, load_config, to_dict, with_overrides
from sctmot.errors import SctmotError
from sctmot.eval.association import SequenceCrops, clip_parts, crop_sequence
from sctmot.io.mot import Sequence
from sctmot.io.weights import load_weights, save_weights
from sctmot.models.appearance import (
    APPEARANCES,
    KIND,
    AppearanceBranch,
    AppearanceConfig,
    association_loss,
    crops_tensor,
    load_appearance,
)
from sctmot.models.smtp import SMTP, SMTPConfig, motion_loss
from sctmot.motion.learned import load_model, save_model
from sctmot.motion.windows import extract_windows
from sctmot.train.engine import (
    MAX_BATCH,
    MAX_EPOCHS,
    MAX_MINUTES,
    MAX_STEPS,
    apply_epoch_checkpoint,
    checkpoint_path,
    read_epoch_checkpoint,
    save_epoch_checkpoint,
    warmup_cosine,
)
from sctmot.train.motion import WindowTensors, balance_weights, evaluate_model, flip_x, zoom


@dataclass
class TrainAssocConfig:
    """Hyperparameters of ``sctmot train assoc`` (recipe ``configs/train-assoc.yaml``).

    Attributes:
        smtp: initial SMTP weights (bundled name or path; ``""``: freshly initialised from ``model``).
        appearance: initial appearance weights (``""``: freshly initialised from ``app_model``).
        model: SMTPConfig fields of a fresh SMTP (with ``smtp=""``), else overrides of the loaded one's config
            (only ``embed_residual`` may add layers, initialised at zero).
        app_model: AppearanceConfig fields of a fresh branch (with ``appearance=""``).
        use_embeddings: False trains the E = 0 control on the same windows and steps.
        smtp_params: ``"all"`` trains every SMTP weight; ``"embedding"`` only the maps from E (``W_e``'s weight, to
            the queries, and ``W_eo`` of ``embed_residual``), so the E = 0 forecasts stay exactly the initial
            model's and all that is learned is how E changes them (the E = 0 control is then the initial model itself).
        train_appearance: the paper's joint stage (the branch trained by L_motion through E and by L_asso);
            False keeps the branch frozen.
        asso_weight: weight of L_asso in L_assoc (with ``train_appearance``).
        epochs, steps_per_epoch, batch_size: optimiser steps of window groups (one swarm each).
        clip, max_ids, clips_per_step: the L_asso clips per step (T' frames, identities per clip).
        lr, appearance_lr: AdamW learning rates of SMTP and the branch (warm-up then cosine decay).
        weight_decay, warmup_steps, grad_clip: optimiser settings.
        balance: per-sequence loss weights ``(cv ADE of the sequence)^-balance``
            (:func:`~sctmot.train.motion.balance_weights`; 0: every window alike).
        jitter: box noise before cropping (fraction of the box size).
        photometric: per-batch brightness/contrast change of the crops (joint training only).
        flip: horizontal flip (positions and crops); zoom: camera zoom range about a random centre.
        max_minutes: stop after this many minutes (0: no limit).
        threads: torch CPU threads (0: the process's setting).
        seed: seed of the draws and the crop jitter.
    """

    smtp: str = "smtp"
    appearance: str = "appearance-synthswarm"
    model: dict[str, Any] = field(default_factory=dict)
    app_model: dict[str, Any] = field(default_factory=dict)
    use_embeddings: bool = True
    smtp_params: str = "embedding"
    train_appearance: bool = False
    asso_weight: float = 1.0
    epochs: int = 4
    steps_per_epoch: int = 400
    batch_size: int = 16
    clip: int = 16
    max_ids: int = 16
    clips_per_step: int = 1
    lr: float = 3e-3
    appearance_lr: float = 3e-4
    weight_decay: float = 1e-4
    warmup_steps: int = 50
    grad_clip: float = 1.0
    balance: float = 1.0
    jitter: float = 0.08
    photometric: float = 0.15
    flip: bool = True
    zoom: tuple[float, float] = (0.8, 1.25)
    max_minutes: float = 0.0
    threads: int = 0
    seed: int = 0

    #: Intervals of the numeric fields (:func:`sctmot.config.check_ranges`; other floats finite, ints >= 0).
    RANGES: ClassVar[dict[str, str]] = {
        "threads": "[0, 1024]",  # torch intra-op threads (0: torch's default), as --threads
        "asso_weight": "[0, inf)",
        "epochs": f"[1, {MAX_EPOCHS}]",
        "steps_per_epoch": f"[1, {MAX_STEPS}]",
        "batch_size": f"[1, {MAX_BATCH}]",
        "clip": "[2, 1000]",  # T', as the tracker's window (MAX_WINDOW)
        "max_ids": f"[2, {MAX_BATCH}]",
        "clips_per_step": f"[1, {MAX_BATCH}]",
        "lr": "(0, 10]",  # above 10 is a typo (and 1e308 overflows float32)
        "appearance_lr": "(0, 10]",  # above 10 is a typo (and 1e308 overflows float32)
        "weight_decay": "[0, inf)",
        "grad_clip": "(0, inf]",  # inf: the norm measured, not clipped
        "balance": "[0, inf)",
        "jitter": "[0, inf)",
        "photometric": "[0, 1)",
        "zoom": "(0, inf)",
        "max_minutes": f"[0, {MAX_MINUTES}]",
        "seed": "[0, 4294967295]",  # numpy's seed range (2**64 overflowed)
    }

    def __post_init__(self) -> None:
        check_ranges(self, "train assoc config", self.RANGES)
        if not self.use_embeddings and self.smtp_params == "embedding" and not self.train_appearance:
            raise SctmotError(
                "train assoc config: use_embeddings false with smtp_params embedding trains nothing (only the maps "
                "from E train, and E = 0); that control is the initial SMTP itself, or use smtp_params all"
            )
        check_pairs(self, "train assoc config", ["zoom"])
        if not self.appearance:
            self.app_config()
        if not self.smtp:  # a loaded SMTP's overrides are checked with its stored config when it is read
            from_dict(SMTPConfig, self.model, "train assoc config: model")

    def app_config(self) -> AppearanceConfig:
        """The settings of a fresh appearance branch (``app_model``, T' = ``clip``)."""
        return from_dict(AppearanceConfig, {**self.app_model, "window": self.clip}, "train assoc config: app_model")


def recipe_config(recipe: str | Path | None, fields: dict[str, Any] | None = None) -> TrainAssocConfig:
    """A :class:`TrainAssocConfig` from a recipe (YAML path or bundled name), then typed ``fields``."""
    return with_overrides(load_config(TrainAssocConfig, recipe), dict(fields or {}), "train assoc options")


@dataclass
class AssocWindows:
    """Forecast windows with the crop of every agent at every history frame.

    Attributes:
        windows: the padded windows (:class:`~sctmot.train.motion.WindowTensors`).
        crop_index: ``(G, N, T)`` int64 row into ``crops`` (``-1``: no crop, E = 0 there).
        crops: ``(M, c, c, 3)`` uint8, the crops of every sequence concatenated.
        banks: the per-sequence crops (L_asso clips); their rows start at ``offsets``.
    """

    windows: WindowTensors
    crop_index: torch.Tensor
    crops: np.ndarray
    banks: list[SequenceCrops]
    offsets: np.ndarray

    @classmethod
    def from_sequences(
        cls,
        seqs: SequenceABC[Sequence],
        config: AppearanceConfig,
        history: int,
        horizon: int,
        jitter: float,
        rng: np.random.Generator,
        progress: bool = True,
        desc: str = "crop",
    ) -> AssocWindows:
        """Windows and crops of ``seqs`` (every gt box cropped, whatever its visibility: a detector's box of a
        half-hidden UAV is cropped too)."""
        from tqdm import tqdm

        if not seqs:
            raise SctmotError("no sequence with images and gt to train on")
        groups, seq_of, index, banks, offsets, start = [], [], [], [], [], 0
        for i, s in enumerate(tqdm(seqs, desc, disable=not progress)):
            bank = crop_sequence(s, config, jitter, 0.0, rng)
            key = bank.frames * (int(bank.ids.max()) + 1) + bank.ids
            order = np.argsort(key)
            for g in extract_windows(s.load_gt(), s.info, history, horizon):
                frames = g.frame - history + np.arange(history)  # (T,) 1-based history frames
                want = frames[None, :] * (int(bank.ids.max()) + 1) + g.ids[:, None].astype(np.int64)  # (N, T)
                pos = np.clip(np.searchsorted(key, want, sorter=order), 0, len(key) - 1)
                row = order[pos]
                ok = (key[row] == want) & (g.ids[:, None] <= bank.ids.max())
                index.append(np.where(ok, row + start, -1))
                groups.append(g)
                seq_of.append(i)
            banks.append(bank)
            offsets.append(start)
            start += len(bank.crops)
        windows = WindowTensors.from_groups(groups, np.array(seq_of, int))
        n = windows.positions.shape[1]
        crop_index = torch.full((len(groups), n, history), -1, dtype=torch.int64)
        for g, idx in enumerate(index):
            crop_index[g, : len(idx)] = torch.as_tensor(idx)
        return cls(windows, crop_index, np.concatenate([b.crops for b in banks]), banks, np.array(offsets))


def flat_embeddings(branch: AppearanceBranch, crops: torch.Tensor) -> torch.Tensor:
    """SMTP's E of crops ``(M, 3, c, c)``: the ``n`` part vectors concatenated, ``(M, n·d)``."""
    return branch(crops).flatten(1)


@torch.no_grad()
def embed_all(branch: AppearanceBranch, crops: np.ndarray, flip: bool = False, batch: int = 1024) -> torch.Tensor:
    """:func:`flat_embeddings` of every crop ``(M, c, c, 3)`` (mirrored left-right with ``flip``): ``(M, n·d)``."""
    branch.eval()
    out = []
    for s in range(0, len(crops), batch):
        c = crops[s : s + batch]
        out.append(flat_embeddings(branch, crops_tensor(c[:, :, ::-1] if flip else c)))
    return torch.cat(out) if out else torch.zeros(0, branch.config.parts * branch.config.dim)


def gather_embeddings(table: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """``E`` ``(..., d)`` of crop rows ``index`` ``(...)`` from ``table`` ``(M, d)``; zero where ``index < 0``."""
    e = table[index.clamp(min=0)]
    return e * (index >= 0)[..., None].to(e.dtype)


def _initial_models(cfg: TrainAssocConfig) -> tuple[SMTP, AppearanceBranch, dict]:
    """SMTP (``W_e`` zeroed when its weights were trained with E = 0; a fresh one gets ``embed_dim`` = the branch's
    ``parts · dim``) and the appearance branch, in train mode."""
    if cfg.appearance:
        branch = load_appearance(cfg.appearance, fuse=False)
    else:
        branch = APPEARANCES.build("homa", cfg.app_config())
    want = branch.config.parts * branch.config.dim
    if cfg.smtp:
        smtp, info = _load_smtp(cfg.smtp, cfg.model)
        if cfg.use_embeddings and not info.get("embeddings"):
            torch.nn.init.zeros_(smtp.w_e.weight)  # step 0 = the E = 0 forecasts
    else:
        smtp = SMTP(from_dict(SMTPConfig, {"embed_dim": want, **cfg.model}, "model"))
    if cfg.use_embeddings and smtp.config.embed_dim != want:
        raise SctmotError(f"SMTP embed_dim={smtp.config.embed_dim} but the branch gives parts x dim = {want}")
    return smtp.train(), branch, {"smtp": cfg.smtp, "appearance": cfg.appearance}


def _load_smtp(path: str, overrides: dict[str, Any]) -> tuple[SMTP, dict[str, Any]]:
    """SMTP weights ``path`` with ``overrides`` of its config; weights of layers the overrides add (``w_eo`` of
    ``embed_residual``) keep their initialisation."""
    if not overrides:
        smtp, _, info = load_model(path, "smtp")
        return smtp, info
    w = load_weights(path, kinds=("smtp",))
    smtp = SMTP(from_dict(SMTPConfig, {**w.config, **overrides}, "model"))
    missing, unexpected = smtp.load_state_dict(w.tensors, strict=False)
    if unexpected or any(not k.startswith("w_eo.") for k in missing):
        raise SctmotError(f"{w.path}: --model overrides change layers the weights hold ({missing or unexpected})")
    return smtp, w.info


def train_assoc(
    train_seqs: SequenceABC[Sequence],
    out: str | Path,
    cfg: TrainAssocConfig | None = None,
    val_seqs: SequenceABC[Sequence] | None = None,
    resume: bool = False,
    progress: bool = True,
    extra: dict[str, Any] | None = None,
    log: Callable[[str], None] | None = print,
) -> dict[str, Any]:
    """Stage 2: train SMTP with E (and, with ``train_appearance``, the branch) and write the best epoch to ``out``.

    Args:
        train_seqs: sequences with images and gt.
        out: output SMTP ``.safetensors``; the checkpoint is ``<out>.ckpt``.
        cfg: hyperparameters.
        val_seqs: validation sequences (default: the training sequences).
        resume: continue from ``<out>.ckpt`` when it exists.
        progress: progress bars (crops, steps with both losses).
        extra: metadata stored with the weights (the training command).
        log: one line per epoch (``None``: silent).

    Returns:
        ``epochs``, ``best_epoch``, ``best_val_ade_px`` and the per-epoch ``history``.
    """
    from tqdm import tqdm

    cfg = cfg or TrainAssocConfig()
    say = log or (lambda _msg: None)
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    smtp, branch, init = _initial_models(cfg)
    out = Path(out)
    ckpt = checkpoint_path(out)
    modules = {"smtp": smtp, "branch": branch}
    found = read_epoch_checkpoint(ckpt, modules, "assoc") if resume else None  # before cropping
    t, p = smtp.config.history, smtp.config.horizon
    joint = cfg.use_embeddings and cfg.train_appearance
    rng = np.random.default_rng(cfg.seed)
    train = AssocWindows.from_sequences(train_seqs, branch.config, t, p, cfg.jitter, rng, progress, "crop train")
    val = train
    if val_seqs is not None:
        val = AssocWindows.from_sequences(val_seqs, branch.config, t, p, cfg.jitter, rng, progress, "crop val")
    if cfg.balance > 0:
        train.windows.weight = balance_weights(train.windows, cfg.balance)
    say(f"train: {len(train.banks)} sequences, {len(train.windows)} window groups, {len(train.crops)} crops; "
        f"val: {len(val.banks)} sequences, {int(val.windows.target_mask.sum())} windows")  # fmt: skip
    if cfg.smtp_params not in ("all", "embedding"):
        raise SctmotError(f"smtp_params={cfg.smtp_params!r}: use 'all' or 'embedding'")
    e_path = [smtp.w_e.weight, *(smtp.w_eo.parameters() if smtp.config.embed_residual else ())]
    trained = list(smtp.parameters()) if cfg.smtp_params == "all" else e_path
    for q in smtp.parameters():
        q.requires_grad_(cfg.smtp_params == "all" or any(q is e for e in e_path))
    params = [{"params": trained, "lr": cfg.lr}]
    if joint:
        params.append({"params": list(branch.parameters()), "lr": cfg.appearance_lr})
    opt = torch.optim.AdamW(params, weight_decay=cfg.weight_decay)
    total = cfg.epochs * cfg.steps_per_epoch
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda it: warmup_cosine(it, total, cfg.warmup_steps))
    app_out = out.with_name(f"{out.stem}-appearance{out.suffix}")
    state: dict[str, Any] = {"epoch": 0, "best": math.inf, "best_epoch": 0, "history": []}
    if found is not None:
        state = apply_epoch_checkpoint(found, ckpt, opt, sched)
        say(f"resumed from {ckpt} at epoch {state['epoch']}")
    frozen: tuple[torch.Tensor, torch.Tensor] | None = None
    if cfg.use_embeddings and not joint:  # the branch never changes: embed every crop once (and mirrored)
        frozen = embed_all(branch, train.crops), embed_all(branch, train.crops, flip=True)
    sample_p = np.array([len(b.crops) for b in train.banks], np.float64)
    sample_p /= sample_p.sum()
    if state["epoch"] == 0:
        first = evaluate_assoc(smtp, branch if cfg.use_embeddings else None, val)
        say(f"epoch 0 (initial weights): val ADE {first['ade_px']:.3f}px FDE {first['fde_px']:.3f}px")
    start = time.monotonic()
    while state["epoch"] < cfg.epochs:
        smtp.train()
        branch.train(joint)
        gen = torch.Generator().manual_seed(cfg.seed + 7919 * (state["epoch"] + 1))
        step_rng = np.random.default_rng(cfg.seed + 7919 * (state["epoch"] + 1))
        batches = train.windows.batches(cfg.batch_size, step_rng)
        runs = {"l_motion": math.nan, "l_asso": math.nan}
        bar = tqdm(range(cfg.steps_per_epoch), desc=f"epoch {state['epoch'] + 1}", disable=not progress)
        for it in bar:
            idx = batches[it % len(batches)]
            pos, tgt, _, mask, tmask, _ = train.windows.batch(idx)
            flip = torch.rand(len(idx), generator=gen) < 0.5 if cfg.flip else torch.zeros(len(idx), dtype=torch.bool)
            pos, tgt = flip_x(pos, tgt, flip)
            pos, tgt = zoom(pos, tgt, cfg.zoom, gen)
            emb = None
            if cfg.use_embeddings:
                index = train.crop_index[torch.as_tensor(idx), : pos.shape[1]]  # (B, N, T)
                emb = _batch_embeddings(branch, train.crops, index, flip, frozen, cfg.photometric, step_rng)
            weight = train.windows.weight[torch.as_tensor(idx)]
            l_motion = motion_loss(smtp(pos, mask, emb), tgt, tmask, weight) * 100  # % of the image size
            loss = l_motion
            l_asso = torch.zeros(())
            if joint and cfg.asso_weight > 0:
                l_asso = _asso_loss(branch, train.banks, cfg, sample_p, step_rng)
                loss = loss + cfg.asso_weight * l_asso
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_([q for g in params for q in g["params"]], cfg.grad_clip)
            opt.step()
            sched.step()
            for k, v in (("l_motion", l_motion), ("l_asso", l_asso)):
                runs[k] = v.item() if math.isnan(runs[k]) else 0.95 * runs[k] + 0.05 * v.item()
            bar.set_postfix(l_motion=f"{runs['l_motion']:.3f}", l_asso=f"{runs['l_asso']:.3f}")
        metrics = evaluate_assoc(smtp, branch if cfg.use_embeddings else None, val)
        state["epoch"] += 1
        state["history"].append({"epoch": state["epoch"], **runs, **metrics})
        improved = metrics["ade_px"] < state["best"]
        if improved:
            state.update(best=metrics["ade_px"], best_epoch=state["epoch"])
            info = {**(extra or {}), "epoch": state["epoch"], "val": metrics, "train_config": to_dict(cfg),
                    "init": init, "embeddings": cfg.use_embeddings,
                    "appearance": str(app_out) if joint else cfg.appearance}  # fmt: skip
            save_model(smtp, "smtp", out, info)
            if joint:
                save_weights(app_out, branch.state_dict(), KIND, to_dict(branch.config), {**info, "smtp": str(out)})
        say(f"epoch {state['epoch']}: L_motion {runs['l_motion']:.4f}  L_asso {runs['l_asso']:.4f}  "
            f"val ADE {metrics['ade_px']:.3f}px FDE {metrics['fde_px']:.3f}px{'  *' if improved else ''}")  # fmt: skip
        save_epoch_checkpoint(ckpt, modules, opt, sched, state, "assoc")
        if cfg.max_minutes and (time.monotonic() - start) / 60 > cfg.max_minutes:
            say(f"stopping: time budget of {cfg.max_minutes} min reached")
            break
    best = next((h for h in state["history"] if h["epoch"] == state["best_epoch"]), {})
    return {"epochs": state["epoch"], "best_epoch": state["best_epoch"],
            "best_val_ade_px": best.get("ade_px", math.inf), "history": state["history"]}  # fmt: skip


def _batch_embeddings(
    branch: AppearanceBranch,
    crops: np.ndarray,
    index: torch.Tensor,
    flip: torch.Tensor,
    frozen: tuple[torch.Tensor, torch.Tensor] | None,
    photometric: float,
    rng: np.random.Generator,
) -> torch.Tensor:
    """E ``(B, N, T, n·d)`` of a batch: from the frozen tables, or through the branch (each distinct crop and flip
    once, with a photometric change per batch)."""
    if frozen is not None:
        plain, mirrored = (gather_embeddings(tab, index) for tab in frozen)
        return torch.where(flip[:, None, None, None], mirrored, plain)
    key = index * 2 + flip[:, None, None].long()  # (B, N, T): crop row and mirror flag
    uniq, inv = torch.unique(key[index >= 0], return_inverse=True)
    rows, mirror = (uniq // 2).numpy(), (uniq % 2).numpy().astype(bool)
    c = crops[rows].copy()
    c[mirror] = c[mirror][:, :, ::-1]
    x = crops_tensor(c)
    if photometric > 0:
        x = (x * (1 + rng.uniform(-photometric, photometric)) + rng.uniform(-photometric, photometric) / 2).clamp(0, 1)
    e = flat_embeddings(branch, x)  # (U, n·d)
    out = e.new_zeros(index.shape + (e.shape[1],))
    out[index >= 0] = e[inv]
    return out


def _asso_loss(
    branch: AppearanceBranch, banks: list[SequenceCrops], cfg: TrainAssocConfig, p: np.ndarray, rng: np.random.Generator
) -> torch.Tensor:
    """Mean L_asso over ``clips_per_step`` clips of T' frames (0 when no clip has a scored term)."""
    total, terms = torch.zeros(()), 0
    for _ in range(cfg.clips_per_step):
        bank = banks[int(rng.choice(len(banks), p=p))]
        index, _ = bank.clip(rng, cfg.clip, cfg.max_ids)
        parts, present = clip_parts(branch, bank, index, cfg.photometric, rng)
        l_sum, n = association_loss(parts, present, branch.config)
        total, terms = total + l_sum, terms + n
    return total / max(terms, 1)


@torch.no_grad()
def evaluate_assoc(smtp: SMTP, branch: AppearanceBranch | None, data: AssocWindows) -> dict[str, float]:
    """:func:`~sctmot.train.motion.evaluate_model` of ``smtp`` on ``data`` with E from ``branch`` (``None``: E = 0)."""
    if branch is None:
        return evaluate_model(smtp, data.windows)
    table = embed_all(branch, data.crops)
    return evaluate_model(smtp, data.windows, embed=lambda idx, n: gather_embeddings(table, data.crop_index[idx, :n]))


__all__ = ["AssocWindows", "TrainAssocConfig", "embed_all", "evaluate_assoc", "recipe_config", "train_assoc"]
