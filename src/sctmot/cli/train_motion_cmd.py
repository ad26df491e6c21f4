"""``sctmot train motion``: train SMTP or EqMotion on the forecast windows of MOT ground truth."""

from __future__ import annotations

import shlex
from pathlib import Path

import click

from sctmot.cli.options import split_option


def _off_by_default(name: str, text: str):
    """A non-negative float option whose default 0 turns its augmentation or weighting off."""
    return click.option(name, type=click.FloatRange(min=0.0), default=0.0, show_default=True, help=text)


@click.command("motion")
@click.option(
    "--data",
    "data",
    required=True,
    help="Comma-separated dataset roots (folders of MOTChallenge sequences with gt/gt.txt), e.g. "
    "../shared/data/uavswarm/train,data/synthswarm/train.",
)
@split_option("Named split applied to every root; use uavswarm-train to keep the uavswarm-val sequences out.")
@click.option("--predictor", type=click.Choice(["smtp", "eqmotion"]), default="smtp", show_default=True)
@click.option("--history", type=click.IntRange(min=2), default=8, show_default=True, help="T, history frames.")
@click.option("--horizon", type=click.IntRange(min=1), default=12, show_default=True, help="P, predicted frames.")
@click.option(
    "--out", required=True, type=click.Path(path_type=Path), help="Output weights (.safetensors); best epoch."
)
@click.option("--epochs", type=click.IntRange(min=1), default=40, show_default=True)
@click.option("--batch-size", type=click.IntRange(min=1), default=32, show_default=True)
@click.option("--lr", type=float, default=1e-3, show_default=True, help="AdamW learning rate (warm-up + cosine).")
@click.option("--patience", type=click.IntRange(min=1), default=6, show_default=True, help="Early-stopping epochs.")
@click.option("--max-minutes", type=float, default=0.0, show_default=True, help="Stop after this wall time (0: none).")
@click.option("--val-fraction", type=float, default=0.15, show_default=True, help="Sequences held out for validation.")
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--threads", type=click.IntRange(min=1), default=1, show_default=True, help="torch CPU threads.")
@click.option("--resume", is_flag=True, help="Continue from OUT.ckpt when it exists (after an interruption).")
@click.option("--no-flip", is_flag=True, help="Disable the horizontal-flip augmentation.")
@click.option("--no-zoom", is_flag=True, help="Disable the zoom augmentation.")
@click.option(
    "--duplicate",
    type=click.FloatRange(0.0, 1.0),
    default=0.5,
    show_default=True,
    help="Fraction of training windows given the frame repeats of a 25->30 fps conversion (every 5th/6th frame).",
)
@_off_by_default(
    "--jitter",
    "Detector-like noise on half the training histories: centre jitter up to this fraction of the box size.",
)
@_off_by_default(
    "--pan",
    "Camera-pan augmentation: half the training windows get one constant velocity added to every UAV, up to "
    "this multiple of the swarm's mean speed (0: off).",
)
@click.option(
    "--model",
    "model_set",
    multiple=True,
    metavar="KEY=VALUE",
    help="Override a model config field (SMTPConfig / EqMotionConfig), e.g. --model anchor=kalman. Repeatable.",
)
@click.option("--no-reverse", is_flag=True, help="Do not also train on every sequence played backwards.")
@_off_by_default(
    "--balance",
    "Weight each training sequence's windows by (its cv ADE)^-P, so a few hard recordings do not set the "
    "model's habits (0: plain Eq. 11 over all windows; 1: every recording counts relative to its difficulty).",
)
@click.option(
    "--select",
    type=click.Choice(["ade", "sequence"]),
    default="ade",
    show_default=True,
    help="Epoch written to OUT: lowest validation ADE over all windows, or lowest mean per-sequence ADE ratio "
    "to cv.",
)
@click.option("--keep-epochs", is_flag=True, help="Also write every epoch's weights to OUT-stem.epochN.safetensors.")
def train_motion(
    data: str,
    split: str,
    predictor: str,
    history: int,
    horizon: int,
    out: Path,
    epochs: int,
    batch_size: int,
    lr: float,
    patience: int,
    max_minutes: float,
    val_fraction: float,
    seed: int,
    threads: int,
    resume: bool,
    no_flip: bool,
    no_zoom: bool,
    no_reverse: bool,
    balance: float,
    select: str,
    keep_epochs: bool,
    jitter: float,
    pan: float,
    duplicate: float,
    model_set: tuple[str, ...],
) -> None:
    """Train a learned motion predictor on every T+P window of the given ground truth.

    A validation split by sequence (--val-fraction) drives early stopping; a checkpoint OUT.ckpt is
    written after every epoch (--resume continues from it); the best epoch is saved to OUT with its
    config, validation figures and this command in the safetensors metadata.

    Example: sctmot train motion --data ../shared/data/uavswarm/train --split uavswarm-train
    --predictor smtp --out src/sctmot/weights/smtp.safetensors
    """
    import torch

    from sctmot.config import parse_overrides
    from sctmot.errors import SctmotError
    from sctmot.io.mot import discover_sequences
    from sctmot.io.splits import select_split
    from sctmot.train.motion import TrainMotionConfig
    from sctmot.train.motion import train_motion as run

    torch.set_num_threads(threads)
    roots = [r for r in data.split(",") if r]
    if not roots:
        raise SctmotError("--data: give at least one dataset root")
    seqs = []
    for root in roots:
        found = discover_sequences(root)
        seqs.extend(select_split(found, split))
    cfg = TrainMotionConfig(
        predictor=predictor,
        history=history,
        horizon=horizon,
        epochs=epochs,
        batch_size=batch_size,
        lr=lr,
        patience=patience,
        max_minutes=max_minutes,
        val_fraction=val_fraction,
        flip=not no_flip,
        reverse=not no_reverse,
        jitter=jitter,
        pan=pan,
        duplicate=duplicate,
        balance=balance,
        select=select,
        keep_epochs=keep_epochs,
        model=parse_overrides(model_set, "--model"),
        zoom=(1.0, 1.0) if no_zoom else TrainMotionConfig().zoom,
        seed=seed,
    )
    command = _command_line(click.get_current_context())
    summary = run(
        seqs, out, cfg, resume=resume, extra={"command": command, "data": roots, "split": split}, log=click.echo
    )
    click.echo(
        f"wrote {out}: best epoch {summary['best_epoch']} of {summary['epochs']}, "
        f"validation ADE {summary['best_val_ade_px']:.3f} px"
    )


def _command_line(ctx: click.Context) -> str:
    """The full command with every option spelled out (stored with the weights, to reproduce them)."""
    parts = ["sctmot", "train", "motion"]
    for param in ctx.command.params:
        value = ctx.params[param.name]
        flag = max(param.opts, key=len)
        if isinstance(value, bool):
            parts += [flag] if value else []
        elif isinstance(value, tuple):
            for v in value:
                parts += [flag, shlex.quote(str(v))]
        else:
            parts += [flag, shlex.quote(str(value))]
    return " ".join(parts)
