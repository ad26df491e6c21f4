"""``sctmot forecast``: ADE/FDE of motion predictors on the windows of MOT ground truth."""

from __future__ import annotations

from pathlib import Path

import click

from sctmot.cli.options import PathArg, dataset_root_option, image_file, output_file, split_option
from sctmot.errors import SctmotError
from sctmot.io.report import check_outside


@click.command("forecast")
@dataset_root_option(
    "--gt",
    "gt_root",
    "Dataset root (folder of MOTChallenge sequences with gt/gt.txt) or one sequence folder.",
)
@split_option("Named sequence split.")
@click.option(
    "--predictors",
    default="cv,cv-last,kalman,eqmotion,smtp",
    show_default=True,
    help="Comma-separated registered predictors (smtp/eqmotion use the bundled weights unless --weights names "
    "them); NAME@T feeds an analytic one only the last T history frames (cv@8 on --history 16 windows).",
)
@click.option(
    "--weights",
    multiple=True,
    help="NAME=PATH of a trained .safetensors or a bundled file's name (repeatable); NAME may be a registered "
    "name (smtp) or a new label (smtp-T4), which is added to the predictors.",
)
@click.option("--history", type=click.IntRange(min=2), default=8, show_default=True, help="T: history frames.")
@click.option("--horizon", type=click.IntRange(min=1), default=12, show_default=True, help="P: forecast frames.")
@click.option(
    "--json",
    "json_out",
    type=PathArg(path_type=Path),
    callback=output_file,
    help="Write overall + per-sequence figures.",
)
@click.option(
    "--plot",
    type=PathArg(path_type=Path),
    callback=image_file,
    help="PNG with one frame's history, truth and forecasts.",
)
@click.option("--plot-seq", help="Sequence to plot (default: the first).")
@click.option(
    "--plot-frame", type=click.IntRange(min=1), help="Target start frame t to plot (default: the most crowded window)."
)
@click.option("--per-sequence", is_flag=True, help="Also print the per-sequence table.")
def forecast(
    gt_root: Path,
    split: str,
    predictors: str,
    weights: tuple[str, ...],
    history: int,
    horizon: int,
    json_out: Path | None,
    plot: Path | None,
    plot_seq: str | None,
    plot_frame: int | None,
    per_sequence: bool,
) -> None:
    """Forecast every window where an object is observed for T+P consecutive frames and report ADE/FDE
    (pixels and normalised by the image diagonal) per predictor, overall and per sequence. The "own" and
    "shared" columns split the pixel error into each UAV's own and the part its whole swarm shares (each
    window group's mean error vector: camera motion or the swarm's change of course).

    Example: sctmot forecast --gt ../shared/data/uavswarm/train --split uavswarm-val --json runs/forecast.json
    """
    from sctmot.config import comma_names
    from sctmot.eval.forecast import evaluate_forecast, format_forecast
    from sctmot.io.report import write_json
    from sctmot.io.splits import discover_roots
    from sctmot.motion.specs import build_predictors, parse_weight_specs

    names = comma_names(predictors, "--predictors", "cv,kalman,smtp", allow_empty=bool(weights))
    if plot is None and (plot_seq is not None or plot_frame is not None):
        raise SctmotError("--plot-seq and --plot-frame choose what --plot draws; give --plot PNG too")
    preds = build_predictors(names, parse_weight_specs(weights), history, horizon)
    seqs = discover_roots([gt_root], split, "--gt")
    for flag, path in (("--plot", plot), ("--json", json_out)):
        if path is not None:
            check_outside(path, seqs, flag)
    if plot and plot_seq is not None and plot_seq not in {s.name for s in seqs}:
        raise SctmotError(f"--plot-seq {plot_seq}: no such sequence; known: {', '.join(s.name for s in seqs)}")
    if plot and plot_frame is not None:  # checked now, not after the forecasts
        shown = next(s for s in seqs if s.name == plot_seq) if plot_seq else seqs[0]  # the sequence --plot draws
        if plot_frame > shown.info.seq_length:
            raise SctmotError(f"--plot-frame {plot_frame}: {shown.name} has {shown.info.seq_length} frames")
    result = evaluate_forecast(seqs, preds, history, horizon, progress=True)
    click.echo(format_forecast(result.overall, f"all {len(seqs)} sequences (T={history}, P={horizon})"))
    if per_sequence:
        for seq, stats in result.per_sequence.items():
            click.echo(format_forecast(stats, seq))
    if json_out:
        doc = {"history": history, "horizon": horizon, "split": split, **result.to_json()}
        click.echo(f"wrote {write_json(json_out, doc)}")
    if plot:
        from sctmot.viz.forecast import plot_forecast

        seq, frame = plot_forecast(seqs, preds, plot, history, horizon, plot_seq, plot_frame)
        click.echo(f"wrote {plot} ({seq}, frame {frame})")
