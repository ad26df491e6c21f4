"""Detector pre-training with ``L_det`` (paper Sec. III-D / IV-B): SGD, EMA, checkpoints, resume, DDP, AMP.

Iteration-based: each step draws ``batch_size`` random annotated frames (per process), augments
them (:mod:`sctmot.models.detector.data`) and takes one SGD step. A checkpoint ``<out>.ckpt`` (model,
EMA, optimizer, AMP scaler, step and every process's random states: the frame draws, the augmentations,
torch's) is written every ``ckpt_every_s`` seconds and after the last step; ``resume=True`` continues from it,
and on CPU the resumed run ends with the uninterrupted run's weights. The final EMA weights go to ``out`` as
safetensors (the current ones also at every checkpoint).

Example (see ``sctmot train detector --help``)::

    cfg = DetectorPreset(model=DetectorConfig.preset("nano"), train=TrainConfig(iters=100))
    train_detector(cfg, ["data/synthswarm/train"], "weights/det.safetensors")
"""

from __future__ import annotations

import contextlib
import time
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from sctmot.config import check_ranges, to_dict, with_overrides
from sctmot.errors import SctmotError
from sctmot.io.mot import Sequence
from sctmot.models.detector.assign import SimOTAAssigner
from sctmot.models.detector.data import AugmentConfig, FrameIndex, TrainAugment
from sctmot.models.detector.loss import DetectionLoss
from sctmot.models.detector.model import Detector, DetectorConfig
from sctmot.models.detector.weights import save_detector
from sctmot.train.engine import (
    MAX_BATCH,
    MAX_MINUTES,
    MAX_STEPS,
    DistContext,
    ModelEMA,
    checkpoint_path,
    load_checkpoint,
    load_states,
    restore_rng_state,
    rng_state,
    save_checkpoint,
    unwrap,
    warmup_cosine,
)

CKPT_KEYS = ("model", "ema", "ema_updates", "optimizer", "step")


@dataclass
class TrainConfig:
    """Optimisation settings; the defaults are the paper's (SGD lr 0.002, momentum 0.9, wd 5e-4).

    Attributes:
        iters: optimisation steps.
        batch_size: images per step per process.
        optimizer: ``sgd`` (the paper's, Nesterov momentum) or ``adamw`` (converges in fewer steps from scratch,
            which the short CPU presets need).
        lr, momentum, weight_decay: optimiser settings (no decay on BatchNorm and biases).
        warmup: linear warm-up steps, then cosine decay to ``min_lr_ratio * lr``.
        ema_decay, ema_tau: weight EMA (the shipped weights are the EMA).
        reg_weight: lambda in ``L_det = lambda L_reg + L_obj + L_cls``.
        l1_weight: weight of YOLOX's optional L1 box term (0 = the paper's loss; see ``DetectionLoss``), for a
            final fine-tuning stage that sharpens the localisation of few-pixel boxes.
        center_radius, min_box: SimOTA candidate radius (strides) and minimum box size (px).
        augment: crop and augmentation settings.
        ckpt_every_s: seconds between checkpoints.
        threads: torch CPU threads per process (0 = leave torch's default).
        seed: base RNG seed (each process adds its rank).
    """

    iters: int = 3000
    batch_size: int = 8
    optimizer: str = "sgd"
    lr: float = 0.002
    momentum: float = 0.9
    weight_decay: float = 5e-4
    warmup: int = 200
    min_lr_ratio: float = 0.05
    ema_decay: float = 0.9998
    ema_tau: float = 500.0
    reg_weight: float = 5.0
    l1_weight: float = 0.0
    center_radius: float = 2.5
    min_box: float = 8.0
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    ckpt_every_s: float = 180.0
    threads: int = 0
    seed: int = 0

    #: Intervals of the numeric fields (:func:`sctmot.config.check_ranges`; other floats finite, ints >= 0).
    RANGES: ClassVar[dict[str, str]] = {
        "threads": "[0, 1024]",  # torch intra-op threads (0: torch's default), as --threads
        "iters": f"[1, {MAX_STEPS}]",
        "batch_size": f"[1, {MAX_BATCH}]",
        "lr": "(0, 10]",  # above 10 is a typo (and 1e308 overflows float32)
        "momentum": "[0, 1)",
        "weight_decay": "[0, inf)",
        "min_lr_ratio": "[0, 1]",
        "ema_decay": "[0, 1)",
        "ema_tau": "(0, inf)",
        "reg_weight": "[0, 1000]",  # above is a typo (1e308: an infinite loss)
        "l1_weight": "[0, 1000]",
        "center_radius": "(0, inf)",
        "min_box": "[0, inf)",
        "ckpt_every_s": f"[0, {60 * MAX_MINUTES}]",  # 0: after every step
        "seed": "[0, 4294967295]",  # numpy's seed range (2**64 overflowed)
    }

    def __post_init__(self) -> None:
        check_ranges(self, "train detector config", self.RANGES)


@dataclass
class DetectorPreset:
    """A preset file ``configs/detector-<name>.yaml``: ``model:`` and ``train:`` sections."""

    model: DetectorConfig = field(default_factory=DetectorConfig)
    train: TrainConfig = field(default_factory=TrainConfig)


def load_detector_preset(preset: str, overrides: dict[str, Any] | None = None) -> DetectorPreset:
    """A :class:`DetectorPreset` from ``configs/detector-<preset>.yaml`` (nano, tiny, s) or a YAML path, with
    ``train:`` fields overridden by the non-``None`` values of ``overrides`` (command-line flags left unset).

    Example:
        >>> p = load_detector_preset("nano", {"iters": 5, "lr": None})
        >>> p.model.width, p.train.iters, p.train.lr
        (0.25, 5, 0.002)
    """
    from sctmot.config import load_config

    name = preset if preset.endswith((".yaml", ".yml")) else f"detector-{preset}"
    p = load_config(DetectorPreset, name)
    given = {k: v for k, v in (overrides or {}).items() if v is not None}
    return replace(p, train=with_overrides(p.train, given, "train detector options"))


def collate(samples: list[tuple[np.ndarray, np.ndarray]]) -> tuple[torch.Tensor, list[torch.Tensor]]:
    """Stack RGB crops to ``(B, 3, H, W)`` float and keep per-image ``(G, 4)`` cx,cy,w,h boxes."""
    imgs = torch.from_numpy(np.stack([s[0] for s in samples])).permute(0, 3, 1, 2).float()
    return imgs, [torch.from_numpy(s[1]).float() for s in samples]


def param_groups(model: nn.Module, weight_decay: float) -> list[dict[str, Any]]:
    """Conv/linear weights decay; BatchNorm parameters and biases do not."""
    decay, no_decay = [], []
    for name, p in model.named_parameters():
        if not p.requires_grad:
            continue
        (no_decay if p.ndim <= 1 or name.endswith(".bias") else decay).append(p)
    return [{"params": decay, "weight_decay": weight_decay}, {"params": no_decay, "weight_decay": 0.0}]


def build_optimizer(tc: TrainConfig, model: nn.Module) -> torch.optim.Optimizer:
    """SGD (paper) or AdamW over :func:`param_groups`."""
    groups = param_groups(model, tc.weight_decay)
    if tc.optimizer == "sgd":
        return torch.optim.SGD(groups, lr=tc.lr, momentum=tc.momentum, nesterov=True)
    if tc.optimizer == "adamw":
        return torch.optim.AdamW(groups, lr=tc.lr, betas=(tc.momentum, 0.999))
    raise SctmotError(f"unknown optimizer {tc.optimizer!r}; known: adamw, sgd")


def train_detector(
    preset: DetectorPreset,
    seqs: list[Sequence],
    out: str | Path,
    resume: bool = False,
    device: str = "auto",
    info: dict[str, Any] | None = None,
    progress: bool = True,
    init: str | Path | None = None,
) -> dict[str, float]:
    """Train and write EMA weights to ``out``; returns the last logged losses (empty on ranks other than 0).

    ``init`` starts from the weights of an earlier run (a path or a bundled name) of the same architecture,
    for fine-tuning on new data; ``resume`` (which wins when ``OUT.ckpt`` exists) continues an interrupted run.
    """
    tc, mc = preset.train, preset.model
    out = Path(out)
    ckpt_path = checkpoint_path(out)
    ctx = DistContext.setup(device)
    if tc.threads > 0 and ctx.device.type == "cpu":
        torch.set_num_threads(tc.threads)
    try:
        state = _read_checkpoint(out) if resume else None  # a bad file fails before the frames are indexed
        frames = FrameIndex(seqs)
        aug = TrainAugment(tc.augment, tuple(mc.input_size))
        torch.manual_seed(tc.seed)
        model: nn.Module = Detector(mc)
        if init is not None:
            _load_init(model, init)
        model = model.to(ctx.device)
        if ctx.device.type == "cpu":
            model = model.to(memory_format=torch.channels_last)  # before DDP, so its gradient buckets match
        opt = build_optimizer(tc, model)
        ema = ModelEMA(model, tc.ema_decay, tc.ema_tau)
        start = 0
        if state is not None:
            load_states(state["path"], {"model": (model, state["model"]), "ema": (ema.ema, state["ema"]),
                                        "optimiser": (opt, state["optimizer"])})  # fmt: skip
            ema.updates = int(state["ema_updates"])
            start = int(state["step"])
        if ctx.distributed:
            model = nn.parallel.DistributedDataParallel(
                model, device_ids=[ctx.local_rank] if ctx.device.type == "cuda" else None
            )
        loss_fn = DetectionLoss(
            tc.reg_weight, SimOTAAssigner(center_radius=tc.center_radius, min_box=tc.min_box), tc.l1_weight
        )
        use_amp = ctx.device.type == "cuda"
        scaler = torch.amp.GradScaler("cuda", enabled=use_amp)
        if state is not None and use_amp and state.get("scaler"):
            scaler.load_state_dict(state["scaler"])
        rng = np.random.default_rng(tc.seed + 1000 * ctx.rank)
        if state is not None:
            rngs = state.get("rng") or []
            if len(rngs) == ctx.world_size:
                restore_rng_state(rngs[ctx.rank], {"frames": rng})
            else:  # an older checkpoint, or one of a run with another number of processes
                if ctx.is_main:
                    n = len(rngs)
                    why = f"the random states of {n} processes, not {ctx.world_size}" if n else "no random states"
                    warnings.warn(f"{state['path']} holds {why}: resume is not exact, the steps after it differ "
                                  "from an uninterrupted run's", stacklevel=2)  # fmt: skip
                rng = np.random.default_rng(tc.seed + 1000 * ctx.rank + start)
        model.train()
        logs: dict[str, float] = {}
        bar = tqdm(
            range(start, tc.iters),
            initial=start,
            total=tc.iters,
            disable=not (progress and ctx.is_main),
            desc="train detector",
            dynamic_ncols=True,
        )
        last_ckpt = time.monotonic()
        for step in bar:
            mult = warmup_cosine(step, tc.iters, tc.warmup, tc.min_lr_ratio)
            for g in opt.param_groups:
                g["lr"] = tc.lr * mult
            imgs, boxes = collate(
                [aug(*frames.load(int(i)), rng) for i in rng.integers(len(frames), size=tc.batch_size)]
            )
            imgs = imgs.to(ctx.device)
            if ctx.device.type == "cpu":
                imgs = imgs.contiguous(memory_format=torch.channels_last)
            boxes = [b.to(ctx.device) for b in boxes]
            classes = [torch.zeros(len(b), dtype=torch.long, device=ctx.device) for b in boxes]
            amp = torch.autocast("cuda", dtype=torch.float16) if use_amp else contextlib.nullcontext()
            with amp:
                parts = loss_fn(model(imgs), boxes, classes)
            opt.zero_grad(set_to_none=True)
            scaler.scale(parts["total"]).backward()
            scaler.unscale_(opt)
            nn.utils.clip_grad_norm_(model.parameters(), 10.0)
            scaler.step(opt)
            scaler.update()
            ema.update(model)
            logs = {k: float(v.detach()) for k, v in parts.items()}
            bar.set_postfix(
                loss=f"{logs['total']:.3f}",
                reg=f"{logs['reg']:.3f}",
                obj=f"{logs['obj']:.3f}",
                cls=f"{logs['cls']:.3f}",
                **({"l1": f"{logs['l1']:.3f}"} if tc.l1_weight > 0 else {}),
                lr=f"{tc.lr * mult:.4g}",
            )
            if _checkpoint_due(ctx, time.monotonic() - last_ckpt > tc.ckpt_every_s or step + 1 == tc.iters):
                rngs = _gather(ctx, rng_state({"frames": rng}))
                if ctx.is_main:
                    save_checkpoint(
                        ckpt_path,
                        {
                            "trainer": "detector",
                            "model": unwrap(model).state_dict(),
                            "ema": ema.ema.state_dict(),
                            "ema_updates": ema.updates,
                            "optimizer": opt.state_dict(),
                            "scaler": scaler.state_dict(),
                            "step": step + 1,
                            "rng": rngs,
                        },
                    )
                    save_detector(ema.ema, out, _provenance(preset, step + 1, info))
                last_ckpt = time.monotonic()
        if ctx.is_main:
            save_detector(ema.ema, out, _provenance(preset, tc.iters, info))
        ctx.barrier()
        return logs if ctx.is_main else {}
    finally:
        ctx.close()


def _read_checkpoint(out: Path) -> dict[str, Any] | None:
    """The checkpoint of a run writing ``out`` (with its ``path``), ``None`` when there is none. Before the one
    naming rule the detector wrote ``<out stem>.ckpt``: such a file is read too, with a warning."""
    path = checkpoint_path(out)
    if not path.is_file():
        old = out.with_suffix(".ckpt")
        if old == path or not old.is_file():
            return None
        warnings.warn(f"resuming from {old}, the checkpoint's name before {path.name}; the run's next checkpoints "
                      f"go to {path}", stacklevel=3)  # fmt: skip
        path = old
    return {**load_checkpoint(path, "detector", CKPT_KEYS), "path": path}


def _checkpoint_due(ctx: DistContext, due: bool) -> bool:
    """``due`` as rank 0 sees it, on every process (the checkpoint gathers all their random states)."""
    if not ctx.distributed:
        return due
    flag = torch.tensor([1 if due else 0], device=ctx.device)
    torch.distributed.broadcast(flag, 0)
    return bool(flag.item())


def _gather(ctx: DistContext, obj: Any) -> list[Any]:
    """``obj`` of every process, by rank."""
    if not ctx.distributed:
        return [obj]
    objs: list[Any] = [None] * ctx.world_size
    torch.distributed.all_gather_object(objs, obj)
    return objs


def _load_init(model: Detector, init: str | Path) -> None:
    """Copy the weights of ``init`` into ``model``; a different architecture is a clear error.

    Inference-only settings (``INFERENCE_FIELDS``: input size, thresholds) may differ: training uses the preset's.
    """
    from sctmot.models.detector.model import INFERENCE_FIELDS
    from sctmot.models.detector.weights import load_detector

    src = load_detector(init)
    diff = {
        k: (v, getattr(model.cfg, k))
        for k, v in vars(src.cfg).items()
        if k not in INFERENCE_FIELDS and getattr(model.cfg, k) != v
    }
    if diff:
        raise SctmotError(f"{init}: --init weights have another architecture (init, preset): {diff}")
    model.load_state_dict(src.state_dict())


def _provenance(preset: DetectorPreset, step: int, info: dict[str, Any] | None) -> dict[str, Any]:
    return {"train": to_dict(preset.train), "step": step, **(info or {})}
