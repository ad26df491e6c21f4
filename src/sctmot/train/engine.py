"""Small shared training engine pieces: distributed setup, EMA, LR schedule, checkpoints.

Distributed data-parallel runs under ``torchrun`` (``WORLD_SIZE``/``RANK`` in the environment):
gloo on CPU, NCCL on GPU. Checkpoints hold only tensors and plain values and load with
``torch.load(weights_only=True)``.

Every ``train`` verb writes its checkpoint to ``<out>.ckpt`` next to its output (:func:`checkpoint_path`) and
stores in it, besides the weights and the optimiser, the random states the rest of the run draws from
(:func:`rng_state`: torch's, CUDA's, Python's and the trainer's own NumPy and torch generators), so that a
killed run resumed from it gives the weights of the uninterrupted run bit for bit (on CPU). A file that is not
such a checkpoint, or one of another trainer, is a :class:`~sctmot.errors.SctmotError` naming it.

Example:
    >>> round(warmup_cosine(0, 100, 10), 3), round(warmup_cosine(10, 100, 10), 3), round(warmup_cosine(100, 100, 10), 3)
    (0.1, 1.0, 0.05)
"""

from __future__ import annotations

import copy
import math
import os
import random
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.distributed as dist
from torch import nn

from sctmot.errors import SctmotError
from sctmot.io.atomic import atomic_path

#: Upper bounds of the trainers' counts, in their configs' ``RANGES``: far above any real run, so that a slip such as
#: ``--epochs 1e15`` is one error and not a run that goes on until it is killed.
MAX_EPOCHS = 100_000  # epochs, early-stopping patience
MAX_STEPS = 10_000_000  # optimiser steps: iterations, steps per epoch
MAX_BATCH = 65_536  # batch sizes, clips per step, validation clips, identities per clip
MAX_MINUTES = 1_000_000  # wall-time limits (about two years), also checkpoint intervals (in seconds: 60 times it)


@dataclass
class DistContext:
    """Process-group facts for this process (a single process when not under torchrun)."""

    rank: int = 0
    world_size: int = 1
    local_rank: int = 0
    device: torch.device = torch.device("cpu")

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.world_size > 1

    @classmethod
    def setup(cls, device: str = "auto") -> DistContext:
        """Join the torchrun process group when ``WORLD_SIZE > 1`` (NCCL on CUDA, gloo otherwise)."""
        world = int(os.environ.get("WORLD_SIZE", "1"))
        rank = int(os.environ.get("RANK", "0"))
        local = int(os.environ.get("LOCAL_RANK", "0"))
        use_cuda = torch.cuda.is_available() if device == "auto" else device.startswith("cuda")
        dev = torch.device(f"cuda:{local}") if use_cuda else torch.device("cpu")
        if use_cuda:
            torch.cuda.set_device(dev)
        if world > 1 and not dist.is_initialized():
            dist.init_process_group("nccl" if use_cuda else "gloo")
        return cls(rank, world, local, dev)

    def barrier(self) -> None:
        if self.distributed:
            dist.barrier()

    def close(self) -> None:
        if self.distributed and dist.is_initialized():
            dist.destroy_process_group()


class ModelEMA:
    """Exponential moving average of weights, ``decay_t = decay * (1 - exp(-t / tau))`` (YOLOX-style ramp)."""

    def __init__(self, model: nn.Module, decay: float = 0.9998, tau: float = 2000.0, updates: int = 0) -> None:
        self.ema = copy.deepcopy(unwrap(model)).eval()
        for p in self.ema.parameters():
            p.requires_grad_(False)
        self.decay, self.tau, self.updates = decay, tau, updates

    @torch.no_grad()
    def update(self, model: nn.Module) -> None:
        self.updates += 1
        d = self.decay * (1 - math.exp(-self.updates / self.tau))
        msd = unwrap(model).state_dict()
        for k, v in self.ema.state_dict().items():
            if v.dtype.is_floating_point:
                v.mul_(d).add_(msd[k].detach(), alpha=1 - d)
            else:
                v.copy_(msd[k])


def unwrap(model: nn.Module) -> nn.Module:
    """The module inside a DistributedDataParallel wrapper (or the module itself)."""
    return model.module if isinstance(model, nn.parallel.DistributedDataParallel) else model


def warmup_cosine(it: int, total: int, warmup: int, min_ratio: float = 0.05) -> float:
    """LR multiplier: linear warm-up from 0.1 over ``warmup`` steps, then cosine down to ``min_ratio``."""
    if it < warmup:
        return 0.1 + 0.9 * it / max(warmup, 1)
    t = min((it - warmup) / max(total - warmup, 1), 1.0)
    return min_ratio + (1 - min_ratio) * 0.5 * (1 + math.cos(math.pi * t))


def checkpoint_path(out: str | Path) -> Path:
    """The checkpoint of a ``train`` verb writing ``out``: ``<out>.ckpt`` next to it (the one rule of every trainer).

    Example:
        >>> checkpoint_path("runs/det.safetensors").as_posix()
        'runs/det.safetensors.ckpt'
    """
    out = Path(out)
    return out.with_name(out.name + ".ckpt")


def rng_state(
    numpy_gens: Mapping[str, np.random.Generator] | None = None, torch_gens: Mapping[str, torch.Generator] | None = None
) -> dict[str, Any]:
    """The random states a training run draws from, in a form ``torch.load(weights_only=True)`` reads: torch's
    global CPU state (and every CUDA device's once CUDA is initialised), Python's ``random``, and the named NumPy
    ``numpy_gens`` and torch ``torch_gens`` generators of the trainer. :func:`restore_rng_state` sets them back.

    Example:
        >>> g = np.random.default_rng(0)
        >>> s = rng_state({"data": g})
        >>> a = g.random(); restore_rng_state(s, {"data": g}); bool(g.random() == a)
        True
    """
    return {
        "torch": torch.get_rng_state(),
        "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() and torch.cuda.is_initialized() else [],
        "python": random.getstate(),
        "numpy": {k: g.bit_generator.state for k, g in (numpy_gens or {}).items()},
        "generators": {k: g.get_state() for k, g in (torch_gens or {}).items()},
    }


def restore_rng_state(
    state: Mapping[str, Any],
    numpy_gens: Mapping[str, np.random.Generator] | None = None,
    torch_gens: Mapping[str, torch.Generator] | None = None,
) -> None:
    """Set the states :func:`rng_state` captured (CUDA's only when the device count matches)."""
    torch.set_rng_state(state["torch"])
    cuda = list(state.get("cuda") or [])
    if cuda and torch.cuda.is_available() and torch.cuda.device_count() == len(cuda):
        torch.cuda.set_rng_state_all(cuda)
    version, internal, gauss = state["python"]
    random.setstate((version, tuple(internal), gauss))
    for k, g in (numpy_gens or {}).items():
        g.bit_generator.state = state["numpy"][k]
    for k, g in (torch_gens or {}).items():
        g.set_state(state["generators"][k])


def save_checkpoint(path: str | Path, state: dict[str, Any]) -> None:
    """Atomically write a checkpoint (:func:`~sctmot.io.atomic.atomic_path`), so a kill never leaves a torn file."""
    with atomic_path(path) as tmp:
        torch.save(state, tmp)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def load_checkpoint(path: str | Path, trainer: str | None = None, keys: Iterable[str] = ()) -> dict[str, Any]:
    """Read a checkpoint written by :func:`save_checkpoint` (tensors and plain values only).

    Args:
        path: the file.
        trainer: the ``train`` verb reading it; a checkpoint another verb wrote (its ``trainer`` entry) is an
            error. Checkpoints written before that entry existed are accepted.
        keys: entries the checkpoint must hold.

    Raises:
        SctmotError: the file cannot be read as a checkpoint (random bytes, truncated, another format), lacks one
            of ``keys``, or was written by another trainer.
    """
    import zipfile

    path = Path(path)
    hint = "delete it or run without --resume"
    try:
        c = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types (pickle, zip, EOF, runtime) for a foreign or torn file
        if path.is_dir() or not zipfile.is_zipfile(path):
            why = "not a complete torch.save file: truncated, or another format"
        elif str(exc).startswith("Weights only load failed"):
            why = "it holds objects other than tensors and plain values"
        else:
            why = _first_line(exc)
        raise SctmotError(f"{path}: not a sctmot training checkpoint ({why}); {hint}") from None
    if not isinstance(c, dict):
        raise SctmotError(f"{path}: not a sctmot training checkpoint (holds a {type(c).__name__}); {hint}")
    missing = [k for k in keys if k not in c]
    if missing:
        raise SctmotError(f"{path}: not a sctmot training checkpoint (no {', '.join(missing)}); {hint}")
    if trainer is not None and c.get("trainer", trainer) != trainer:
        raise SctmotError(f"{path}: a checkpoint of 'train {c['trainer']}', not of 'train {trainer}'; {hint}")
    return c


def load_states(path: str | Path, pairs: Mapping[str, tuple[Any, Any]]) -> None:
    """``obj.load_state_dict(state)`` for each ``name: (obj, state)`` of a checkpoint ``path``; a state that does
    not fit this run's model or optimiser (another architecture or recipe) is a :class:`SctmotError` naming it."""
    for name, (obj, state) in pairs.items():
        try:
            obj.load_state_dict(state)
        except (RuntimeError, ValueError, KeyError, TypeError, AttributeError) as exc:
            why = _module_mismatch(obj, state) if isinstance(obj, nn.Module) else None
            raise SctmotError(
                f"{path}: its {name} does not fit this run ({why or _first_line(exc)}); the checkpoint was written "
                "with other settings: delete it or run without --resume"
            ) from None


def _module_mismatch(module: nn.Module, state: Any) -> str | None:
    """How the tensors of ``state`` differ from ``module``'s (names, shapes), in a few words."""
    if not isinstance(state, Mapping):
        return f"a {type(state).__name__}, not a state dict"
    own = module.state_dict()
    shapes = [k for k in own if k in state and tuple(own[k].shape) != tuple(getattr(state[k], "shape", ()))]
    missing = [k for k in own if k not in state]
    unexpected = [k for k in state if k not in own]
    parts = []
    if shapes:
        k = shapes[0]
        parts.append(f"{len(shapes)} tensor(s) of another shape, e.g. {k} {tuple(state[k].shape)} in the file and "
                     f"{tuple(own[k].shape)} here")  # fmt: skip
    if missing:
        parts.append(f"{len(missing)} missing, e.g. {missing[0]}")
    if unexpected:
        parts.append(f"{len(unexpected)} this model lacks, e.g. {unexpected[0]}")
    return "; ".join(parts) or None


EPOCH_KEYS = ("opt", "sched", "state")


def save_epoch_checkpoint(
    path: str | Path,
    modules: dict[str, nn.Module],
    opt: Any,
    sched: Any,
    state: dict[str, Any],
    trainer: str | None = None,
) -> None:
    """The checkpoint of an epoch-based ``train`` verb: each of ``modules`` under its key, the optimiser, the
    scheduler, the loop's ``state`` (epoch, best, history), the ``trainer`` that wrote it and the global random
    states (:func:`rng_state`; the per-epoch generators of these verbs are seeded from the epoch)."""
    blob = {k: m.state_dict() for k, m in modules.items()}
    blob |= {"opt": opt.state_dict(), "sched": sched.state_dict(), "state": state, "rng": rng_state()}
    save_checkpoint(path, {**blob, **({"trainer": trainer} if trainer else {})})


def read_epoch_checkpoint(
    path: str | Path, modules: dict[str, nn.Module], trainer: str | None = None
) -> dict[str, Any] | None:
    """Read the :func:`save_epoch_checkpoint` file ``path`` (checked by :func:`load_checkpoint`) and load its weights
    into ``modules``; ``None`` when ``path`` does not exist. Call it as soon as the modules are built, before any
    long preparation, so that a bad or mismatched file fails at once; :func:`apply_epoch_checkpoint` does the rest."""
    path = Path(path)
    if not path.is_file():
        return None
    c = load_checkpoint(path, trainer, (*modules, *EPOCH_KEYS))
    load_states(path, {k: (m, c[k]) for k, m in modules.items()})
    return c


def apply_epoch_checkpoint(c: dict[str, Any], path: str | Path, opt: Any, sched: Any) -> dict[str, Any]:
    """Load the optimiser, scheduler and global random states of a checkpoint :func:`read_epoch_checkpoint` read;
    its loop state."""
    load_states(path, {"optimiser": (opt, c["opt"])})
    load_states(path, {"scheduler": (sched, c["sched"])})
    if "rng" in c:
        restore_rng_state(c["rng"])
    return c["state"]


def resume_epoch_checkpoint(
    path: str | Path, modules: dict[str, nn.Module], opt: Any, sched: Any, trainer: str | None = None
) -> dict | None:
    """Load a :func:`save_epoch_checkpoint` file into ``modules``, ``opt`` and ``sched``; its loop state, or
    ``None`` when ``path`` does not exist."""
    c = read_epoch_checkpoint(path, modules, trainer)
    return None if c is None else apply_epoch_checkpoint(c, path, opt, sched)
