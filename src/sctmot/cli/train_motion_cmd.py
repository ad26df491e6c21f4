"""``sctmot train motion``: train SMTP or EqMotion on the forecast windows of MOT ground truth."""

from __future__ import annotations

from pathlib import Path

import click

from sctmot.cli.options import PathArg, check_train_output, command_line, recipe_field, recipe_help, split_option

RECIPE_HELP = recipe_help("TrainMotionConfig", "train-motion-smtp, train-motion-eqmotion")


@click.command("motion")
@click.option(
    "--data",
    "data",
    required=True,
    help="Comma-separated dataset roots (folders of MOTChallenge sequences with gt/gt.txt), e.g. "
    "../shared/data/uavswarm/train,data/synthswarm/train.",
)
@split_option("Named split applied to every root; use uavswarm-train to keep the uavswarm-val sequences out.")
@click.option("--config", "recipe", default=None, help=RECIPE_HELP)
@click.option("--predictor", type=click.Choice(["smtp", "eqmotion"]), default=None, help="Model kind (recipe: smtp).")
@recipe_field("--history", "T, history frames.", click.IntRange(min=2))
@recipe_field("--horizon", "P, predicted frames.", click.IntRange(min=1))
@click.option("--out", required=True, type=PathArg(path_type=Path), help="Output weights (.safetensors); best epoch.")
@recipe_field("--epochs", "Epochs.", click.IntRange(min=1))
@recipe_field("--batch-size", "Window groups per step.", click.IntRange(min=1))
@recipe_field("--lr", "AdamW learning rate (warm-up + cosine).")
@recipe_field("--patience", "Early-stopping epochs.", click.IntRange(min=1))
@recipe_field("--max-minutes", "Stop after this wall time (0: none).")
@recipe_field("--val-fraction", "Share of the sequences held out for validation.")
@recipe_field("--seed", "Random seed.", int)
@click.option("--threads", type=click.IntRange(1, 1024), default=1, show_default=True, help="torch CPU threads.")
@click.option("--resume", is_flag=True, help="Continue from OUT.ckpt when it exists (after an interruption).")
@click.option("--no-flip", is_flag=True, help="Disable the horizontal-flip augmentation.")
@click.option("--no-zoom", is_flag=True, help="Disable the zoom augmentation.")
@recipe_field(
    "--duplicate",
    "Fraction of training windows given the frame repeats of a 25->30 fps conversion (every 5th/6th frame).",
    click.FloatRange(0.0, 1.0),
)
@recipe_field(
    "--jitter",
    "Detector-like noise on half the training histories: centre jitter up to this fraction of the box size (0: off).",
    click.FloatRange(min=0.0),
)
@recipe_field(
    "--pan",
    "Camera-pan augmentation: half the training windows get one constant velocity added to every UAV, up to "
    "this multiple of the swarm's mean speed (0: off).",
    click.FloatRange(min=0.0),
)
@click.option(
    "--model",
    "model_set",
    multiple=True,
    metavar="KEY=VALUE",
    help="Override a model config field (SMTPConfig / EqMotionConfig), e.g. --model anchor=kalman. Repeatable.",
)
@click.option("--no-reverse", is_flag=True, help="Do not also train on every sequence played backwards.")
@recipe_field(
    "--balance",
    "Weight each training sequence's windows by (its cv ADE)^-P, so a few hard recordings do not set the "
    "model's habits (0: plain Eq. 11 over all windows; 1: every recording counts relative to its difficulty).",
    click.FloatRange(min=0.0),
)
@recipe_field(
    "--select",
    "Epoch written to OUT: lowest validation ADE over all windows (ade), or lowest mean per-sequence ADE ratio "
    "to cv (sequence).",
    click.Choice(["ade", "sequence"]),
)
@click.option("--keep-epochs", is_flag=True, help="Also write every epoch's weights to OUT-stem.epochN.safetensors.")
def train_motion(
    data: str,
    split: str,
    recipe: str | None,
    out: Path,
    resume: bool,
    no_flip: bool,
    no_zoom: bool,
    no_reverse: bool,
    keep_epochs: bool,
    threads: int,
    model_set: tuple[str, ...],
    **fields: object,
) -> None:
    """Train a learned motion predictor on every T+P window of the given ground truth.

    The hyperparameters come from --config (a recipe YAML), then the flags given. A validation split by
    sequence (--val-fraction) drives early stopping; a checkpoint OUT.ckpt is written after every epoch
    (--resume continues from it, exactly: the same weights as a run never stopped); the best epoch is saved
    to OUT with its config, validation figures, the recipe and this command in the safetensors metadata.

    Example: sctmot train motion --config train-motion-smtp --data ../shared/data/uavswarm/train
    --split uavswarm-train --out runs/motion/smtp.safetensors
    """
    import torch

    from sctmot.io.splits import discover_roots
    from sctmot.train.motion import recipe_config
    from sctmot.train.motion import train_motion as run

    torch.set_num_threads(threads)
    flags = {k: v for k, v in fields.items() if v is not None}
    flags |= {"flip": False} if no_flip else {}
    flags |= {"reverse": False} if no_reverse else {}
    flags |= {"zoom": (1.0, 1.0)} if no_zoom else {}
    flags |= {"keep_epochs": True} if keep_epochs else {}
    cfg = recipe_config(recipe, flags, model_set)
    roots = [r for r in data.split(",") if r]
    seqs = discover_roots(data, split, "--data")
    check_train_output(out, inputs=seqs)
    command = command_line(click.get_current_context())
    info = {"command": command, "data": roots, "split": split, "recipe": recipe}
    summary = run(seqs, out, cfg, resume=resume, extra=info, log=click.echo)
    click.echo(
        f"wrote {out}: best epoch {summary['best_epoch']} of {summary['epochs']}, "
        f"validation ADE {summary['best_val_ade_px']:.3f} px"
    )
