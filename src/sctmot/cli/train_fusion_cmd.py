"""``sctmot train fusion``: stage 3, the detector's fusion hook (TG-STFF) on gt clips of T + 1 frames."""

from __future__ import annotations

from pathlib import Path

import click

from sctmot.cli.options import recipe_field, train_data_options, train_info, train_inputs


@click.command("fusion")
@train_data_options(
    "data/synthswarm/train",
    "Comma-separated validation roots (e.g. data/synthswarm/val); the epoch with the lowest fused L_det on "
    "a fixed draw of their clips is written. Default: the training sequences.",
    "TrainFusionConfig:train-fusion",
    "Output detector weights (.safetensors).",
)
@recipe_field("--detector", "The trained detector to start from (bundled name or path).", str)
@recipe_field(
    "--fusion",
    "The fusion module trained: tgstff, the IMA baseline, or identity (with --train-head: the "
    "head alone on the same clips, an ablation's control).",
    click.Choice(["tgstff", "ima", "identity"]),
)
@recipe_field("--cache-dir", "Keep the frozen neck's RoI features here between runs.", str)
@recipe_field("--history", "T, frames of RoI features per tracklet.", click.IntRange(min=1))
@recipe_field(
    "--train-head/--freeze-head", "Train the detection head too (the recipe does); backbone and neck stay frozen.", bool
)
@recipe_field(
    "--forecast-share",
    "Share of clips whose priors are the predictor's forecasts from the noisy gt "
    "history (the rest: noisy gt centres at t).",
    click.FloatRange(0.0, 1.0),
)
@recipe_field("--predictor", "Motion predictor of those forecasts (e.g. smtp, kalman).", str)
@recipe_field(
    "--ghosts", "Per kept tracklet, the probability of one more prior where no UAV is.", click.FloatRange(0.0, 1.0)
)
@recipe_field(
    "--head-lr", "The head's learning rate with --train-head (recipe: 5e-5).", click.FloatRange(min=0.0, min_open=True)
)
@recipe_field("--epochs", "Epochs.", click.IntRange(min=1))
@recipe_field("--steps-per-epoch", "Optimiser steps per epoch.", click.IntRange(min=1))
@recipe_field("--lr", "AdamW learning rate (warm-up + cosine).", click.FloatRange(min=0.0, min_open=True))
@recipe_field("--max-minutes", "Stop after this wall time (0: none).", click.FloatRange(min=0.0))
@recipe_field("--seed", "Random seed.", int)
def train_fusion(
    data: str, val_data: str | None, split: str, recipe: str | None, out: Path, threads: int, resume: bool,
    **fields: object,
) -> None:  # fmt: skip
    """Stage 3 (paper Sec. III-C): train TG-STFF inside a trained detector with the detector's own loss.

    The backbone and neck stay frozen: every annotated frame's neck maps are computed once and the RoI features of
    its gt boxes cached (Eq. 12). Each clip is a frame t whose identities also have boxes in the T frames before;
    their priors are the gt centres at t with detector-like noise, or (--forecast-share) the predictor's forecast
    from their noisy gt history, some dropped, some ghosts added where no UAV is (--ghosts); their histories the
    cached features; L_det of frame t through the fused maps trains the fusion and the head (--freeze-head: the
    fusion alone; a step with a non-finite gradient is skipped). OUT.ckpt
    after every epoch (--resume continues); the best epoch by validation L_det is written to OUT as a detector
    whose config names the fusion, which `sctmot track --detector OUT` feeds online.

    Example: sctmot train fusion --config train-fusion --data data/synthswarm/train,data/replay-train
    --val data/synthswarm/val --out runs/fusion/detector-tgstff.safetensors
    """
    from sctmot.io.report import check_output_dir
    from sctmot.train.fusion import recipe_config
    from sctmot.train.fusion import train_fusion as run

    flags = {k: v for k, v in fields.items() if v is not None}
    cfg = recipe_config(recipe, {**flags, "threads": threads})
    if cfg.cache_dir:  # a file there failed after the detector was loaded, at the tail of the caching bar
        check_output_dir(cfg.cache_dir, "--cache-dir", create=False)
    why = "stage 3 runs the detector on the frames"
    seqs, val = train_inputs(data, val_data, split, out, why, weights=(cfg.detector,))
    info = train_info(data, val_data, recipe)
    summary = run(seqs, out, cfg, val_seqs=val, resume=resume, extra=info, log=click.echo)
    click.echo(f"wrote {out}: best epoch {summary['best_epoch']} of {summary['epochs']}, validation L_det "
               f"{summary['best_val_loss']:.4f} (unfused {summary['unfused_val_loss']:.4f})")  # fmt: skip
