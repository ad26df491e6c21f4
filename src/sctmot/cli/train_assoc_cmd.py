"""``sctmot train assoc``: stage 2, SMTP with appearance queries E (and optionally the branch) on L_assoc."""

from __future__ import annotations

from pathlib import Path

import click

from sctmot.cli.options import recipe_field, train_data_options, train_info, train_inputs


@click.command("assoc")
@train_data_options(
    "data/synthswarm/train,data/replay-train",
    "Comma-separated validation roots (e.g. data/synthswarm/val); the epoch with the lowest forecast ADE on "
    "them is written. Default: the training sequences (a fit figure only).",
    "TrainAssocConfig:train-assoc",
    "Output SMTP weights (.safetensors).",
)
@recipe_field("--smtp", "Initial SMTP weights (bundled name or path).", str)
@recipe_field("--appearance", "Initial appearance weights (bundled name or path).", str)
@recipe_field("--use-embeddings/--no-embeddings", "E from the appearance branch, or the E = 0 control.", bool)
@recipe_field(
    "--smtp-params",
    "SMTP weights trained: all, or only W_e (the map from E to the queries; E = 0 forecasts kept).",
    click.Choice(["all", "embedding"]),
)
@recipe_field("--train-appearance/--freeze-appearance", "Joint L_motion + L_asso, or the branch frozen.", bool)
@recipe_field("--epochs", "Epochs.", click.IntRange(min=1))
@recipe_field("--steps-per-epoch", "Optimiser steps per epoch.", click.IntRange(min=1))
@recipe_field("--batch-size", "Window groups (swarms) per step.", click.IntRange(min=1))
@recipe_field("--lr", "AdamW learning rate of SMTP (warm-up + cosine).", click.FloatRange(min=0.0, min_open=True))
@recipe_field("--max-minutes", "Stop after this wall time (0: none).", click.FloatRange(min=0.0))
@recipe_field("--seed", "Random seed.", int)
@click.option(
    "--model",
    "model_set",
    multiple=True,
    metavar="KEY=VALUE",
    help="Override an SMTPConfig field, e.g. --model embed_residual=true. Repeatable.",
)
def train_assoc(
    data: str,
    val_data: str | None,
    split: str,
    recipe: str | None,
    out: Path,
    threads: int,
    resume: bool,
    model_set: tuple[str, ...],
    **fields: object,
) -> None:
    """Stage 2 (paper Sec. IV-B): train SMTP with its appearance queries E from the appearance branch.

    E of an agent at a history frame is the branch's part embeddings of its crop. Starting from trained SMTP and
    appearance weights (SMTP's W_e zeroed when it was trained with E = 0, so training starts at its forecasts), each
    step minimises L_motion (Eq. 11) on forecast windows and, with --train-appearance, L_asso on T'-frame clips
    too, updating the branch. --no-embeddings trains the E = 0 control on the same windows and steps. A checkpoint
    OUT.ckpt is written after every epoch (--resume continues); the epoch with the lowest validation ADE is saved
    to OUT (with --train-appearance, the branch to OUT's stem + "-appearance.safetensors").

    Example: sctmot train assoc --config train-assoc --data data/synthswarm/train,data/replay-train
    --val data/synthswarm/val --out runs/assoc/smtp-appearance.safetensors
    """
    from sctmot.config import parse_overrides
    from sctmot.train.assoc import recipe_config
    from sctmot.train.assoc import train_assoc as run

    flags = {k: v for k, v in fields.items() if v is not None}
    cfg = recipe_config(recipe, {**flags, "threads": threads})
    if model_set:
        cfg.model = {**cfg.model, **parse_overrides(list(model_set), "--model")}
    why = "stage 2 crops the frames for SMTP's appearance queries"
    joint = cfg.use_embeddings and cfg.train_appearance  # the branch is written next to OUT too
    also = (out.with_name(f"{out.stem}-appearance{out.suffix}"),) if joint and out.name else ()
    seqs, val = train_inputs(data, val_data, split, out, why, also, weights=(cfg.smtp, cfg.appearance))
    info = train_info(data, val_data, recipe)
    summary = run(seqs, out, cfg, val_seqs=val, resume=resume, extra=info, log=click.echo)
    click.echo(f"wrote {out}: best epoch {summary['best_epoch']} of {summary['epochs']}, "
               f"validation ADE {summary['best_val_ade_px']:.3f} px")  # fmt: skip
