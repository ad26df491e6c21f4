"""Training the appearance branch with L_asso (paper Sec. III-D/IV-B, stage 2; the detector stays frozen).

Crops are cut once per sequence from the ground truth (:class:`CropBank`: every visible gt box, jittered as a
detector's boxes are, cut by :func:`~sctmot.models.appearance.crop_boxes`), so an epoch never decodes an image
again. A training clip is T' consecutive frames of one sequence with up to ``max_ids`` of its identities; the loss
is :func:`~sctmot.models.appearance.association_loss` (the softmax over a frame's detections is over the clip's
identities present in that frame: the neighbours in the same swarm are the negatives).

The validation figure is the association top-1 (:func:`~sctmot.eval.association.evaluate_top1`) on a fixed draw
of clips of the validation sequences; the best epoch's weights are written, the checkpoint after every epoch.

Example (a few steps on a tiny rendered clip):
    >>> import tempfile, pathlib
    >>> from sctmot.sim import simulate_dataset
    >>> root = pathlib.Path(tempfile.mkdtemp())
    >>> _ = simulate_dataset(root, "mini", seed=3, sequences=1, frames=20)
    >>> seqs = discover_sequences(root)[:1]
    >>> cfg = TrainAppearanceConfig(epochs=1, steps_per_epoch=2, clip=6, val_clips=2, model={"dim": 8})
    >>> summary = train_appearance(seqs, root / "app.safetensors", cfg, val_seqs=seqs, progress=False, log=None)
    >>> summary["epochs"], 0.0 <= summary["best_top1"] <= 1.0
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

from sctmot.config import check_ranges, from_dict, load_config, to_dict, with_overrides
from sctmot.eval.association import clip_parts, crop_sequences, evaluate_top1, validation_clips
from sctmot.io.mot import Sequence, discover_sequences  # noqa: F401  (doctest)
from sctmot.io.weights import save_weights
from sctmot.models.appearance import APPEARANCES, KIND, AppearanceBranch, AppearanceConfig, association_loss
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


@dataclass
class TrainAppearanceConfig:
    """Hyperparameters of ``sctmot train appearance`` (recipe ``configs/train-appearance.yaml``).

    Attributes:
        model: :class:`~sctmot.models.appearance.AppearanceConfig` fields overriding its defaults.
        clip: frames per training clip (the paper's T' = 16).
        max_ids: identities per clip (a random subset of those present).
        clips_per_step: clips per optimiser step.
        steps_per_epoch: optimiser steps per epoch.
        epochs: epochs (the best by validation top-1 is kept).
        lr: AdamW learning rate (warm-up then cosine decay).
        weight_decay: AdamW weight decay.
        warmup_steps: linear warm-up steps.
        jitter: box noise before cropping, as a fraction of the box size (centre shift and log-scale std):
            the detector's boxes are not the ground truth's.
        min_visibility: gt boxes less visible than this are not cropped.
        photometric: per-clip brightness/contrast change (fraction).
        val_clips: validation clips (fixed draw) per epoch.
        max_minutes: stop after this many minutes (0: no limit); the best weights so far are kept.
        threads: torch CPU threads (0: the process's setting).
        seed: seed of the clip draws, the jitter and the initial weights.
    """

    model: dict[str, Any] = field(default_factory=dict)
    clip: int = 16
    max_ids: int = 16
    clips_per_step: int = 4
    steps_per_epoch: int = 250
    epochs: int = 5
    lr: float = 2e-3
    weight_decay: float = 5e-4
    warmup_steps: int = 50
    jitter: float = 0.08
    min_visibility: float = 0.3
    photometric: float = 0.15
    val_clips: int = 80
    max_minutes: float = 0.0
    threads: int = 0
    seed: int = 0

    #: Intervals of the numeric fields (:func:`sctmot.config.check_ranges`; other floats finite, ints >= 0).
    RANGES: ClassVar[dict[str, str]] = {
        "threads": "[0, 1024]",  # torch intra-op threads (0: torch's default), as --threads
        "clip": "[2, 1000]",  # T', as the tracker's window (MAX_WINDOW)
        "max_ids": f"[2, {MAX_BATCH}]",
        "clips_per_step": f"[1, {MAX_BATCH}]",
        "steps_per_epoch": f"[1, {MAX_STEPS}]",
        "epochs": f"[1, {MAX_EPOCHS}]",
        "lr": "(0, 10]",  # above 10 is a typo (and 1e308 overflows float32)
        "weight_decay": "[0, inf)",
        "jitter": "[0, inf)",
        "min_visibility": "[0, 1]",
        "photometric": "[0, 1)",
        "val_clips": f"[1, {MAX_BATCH}]",
        "max_minutes": f"[0, {MAX_MINUTES}]",
        "seed": "[0, 4294967295]",  # numpy's seed range (2**64 overflowed)
    }

    def __post_init__(self) -> None:
        check_ranges(self, "train appearance config", self.RANGES)
        self.model_config()  # the branch's settings, checked with the recipe

    def model_config(self) -> AppearanceConfig:
        """The :class:`~sctmot.models.appearance.AppearanceConfig` of the branch trained (``model``, T' = ``clip``)."""
        return from_dict(AppearanceConfig, {**self.model, "window": self.clip}, "train appearance config: model")


def recipe_config(recipe: str | Path | None, fields: dict[str, Any] | None = None) -> TrainAppearanceConfig:
    """A :class:`TrainAppearanceConfig` from a recipe (YAML path or bundled name), then typed ``fields``."""
    return with_overrides(load_config(TrainAppearanceConfig, recipe), dict(fields or {}), "train appearance options")


def train_appearance(
    train_seqs: SequenceABC[Sequence],
    out: str | Path,
    cfg: TrainAppearanceConfig | None = None,
    val_seqs: SequenceABC[Sequence] | None = None,
    resume: bool = False,
    progress: bool = True,
    extra: dict[str, Any] | None = None,
    log: Callable[[str], None] | None = print,
) -> dict[str, Any]:
    """Train the appearance branch on the gt identities of ``train_seqs`` and write the best weights to ``out``.

    Args:
        train_seqs: sequences with images and gt.
        out: output ``.safetensors``; the checkpoint is ``<out>.ckpt`` (written after every epoch).
        cfg: hyperparameters.
        val_seqs: validation sequences (default: the training sequences, which only shows the fit).
        resume: continue from ``<out>.ckpt`` when it exists.
        progress: a progress bar per epoch with the running loss.
        extra: metadata stored with the weights (the training command).
        log: one line per epoch (``None``: silent).

    Returns:
        ``epochs`` run, ``best_epoch``, ``best_top1`` and the per-epoch ``history``.
    """
    from tqdm import tqdm

    cfg = cfg or TrainAppearanceConfig()
    say = log or (lambda _msg: None)
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    model_cfg = cfg.model_config()
    torch.manual_seed(cfg.seed)
    model: AppearanceBranch = APPEARANCES.build("homa", model_cfg)
    out = Path(out)
    ckpt = checkpoint_path(out)
    found = read_epoch_checkpoint(ckpt, {"model": model}, "appearance") if resume else None  # before cropping
    rng = np.random.default_rng(cfg.seed)
    banks = crop_sequences(train_seqs, model_cfg, cfg.jitter, cfg.min_visibility, rng, progress, "crop train")
    val_banks = banks
    if val_seqs is not None:
        val_banks = crop_sequences(val_seqs, model_cfg, cfg.jitter, cfg.min_visibility, rng, progress, "crop val")
    clips = validation_clips(val_banks, cfg.val_clips, cfg.clip, cfg.max_ids, cfg.seed)
    say(f"train: {len(banks)} sequences, {sum(len(b.crops) for b in banks)} crops; val: {len(val_banks)} sequences")
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    total = cfg.epochs * cfg.steps_per_epoch
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda it: warmup_cosine(it, total, cfg.warmup_steps))
    state: dict[str, Any] = {"epoch": 0, "best": -1.0, "best_epoch": 0, "history": []}
    if found is not None:
        state = apply_epoch_checkpoint(found, ckpt, opt, sched)
        say(f"resumed from {ckpt} at epoch {state['epoch']}")
    weights_p = np.array([len(b.crops) for b in banks], np.float64)
    weights_p /= weights_p.sum()
    start = time.monotonic()
    while state["epoch"] < cfg.epochs:
        model.train()
        step_rng = np.random.default_rng(cfg.seed + 7919 * (state["epoch"] + 1))
        run = math.nan
        bar = tqdm(range(cfg.steps_per_epoch), desc=f"epoch {state['epoch'] + 1}", disable=not progress)
        for _ in bar:
            loss, terms = torch.zeros(()), 0
            for _c in range(cfg.clips_per_step):
                bank = banks[int(step_rng.choice(len(banks), p=weights_p))]
                index, _ = bank.clip(step_rng, cfg.clip, cfg.max_ids)
                parts, present = clip_parts(model, bank, index, cfg.photometric, step_rng)
                l_sum, n = association_loss(parts, present, model_cfg)
                loss, terms = loss + l_sum, terms + n
            if terms == 0:
                continue
            loss = loss / terms
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            run = loss.item() if math.isnan(run) else 0.95 * run + 0.05 * loss.item()
            bar.set_postfix(l_asso=f"{run:.3f}")
        metrics = evaluate_top1(model, val_banks, clips, model_cfg)
        top1 = metrics["all"]["top1"]
        state["epoch"] += 1
        state["history"].append({"epoch": state["epoch"], "l_asso": run, "val": metrics})
        improved = top1 > state["best"]
        if improved:
            state.update(best=top1, best_epoch=state["epoch"])
            info = {**(extra or {}), "epoch": state["epoch"], "val": metrics, "train_config": to_dict(cfg)}
            save_weights(out, model.state_dict(), KIND, to_dict(model_cfg), info)
        say(f"epoch {state['epoch']}: L_asso {run:.4f}  val top-1 {top1:.4f}{'  *' if improved else ''}")
        save_epoch_checkpoint(ckpt, {"model": model}, opt, sched, state, "appearance")
        if cfg.max_minutes and (time.monotonic() - start) / 60 > cfg.max_minutes:
            say(f"stopping: time budget of {cfg.max_minutes} min reached")
            break
    return {"epochs": state["epoch"], "best_epoch": state["best_epoch"], "best_top1": state["best"],
            "history": state["history"]}  # fmt: skip


__all__ = ["TrainAppearanceConfig", "recipe_config", "train_appearance"]
