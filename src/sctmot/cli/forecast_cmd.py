"""``sctmot forecast``: ADE/FDE of motion predictors on the windows of MOT ground truth."""

from __future__ import annotations

import json
from pathlib import Path

import click

from sctmot.cli.options import dataset_root_option, split_option


def parse_weights(items: tuple[str, ...]) -> dict[str, Path]:
    """``NAME=PATH`` pairs; a bare PATH is named after the model kind stored in the file."""
    from sctmot.errors import SctmotError
    from sctmot.motion.learned import load_weights

    out: dict[str, Path] = {}
    for item in items:
        name, sep, path = item.partition("=")
        if not sep:
            path, name = item, load_weights(item)[1]
        if not name or not path:
            raise SctmotError(f"--weights {item!r}: expected NAME=PATH")
        out[name] = Path(path)
    return out


def build_predictors(names: list[str], weights: dict[str, Path], history: int, horizon: int) -> dict:
    """Predictors by name: registered ones (``smtp``/``eqmotion`` from bundled weights unless given) and
    every ``--weights`` label (its kind read from the file)."""
    from sctmot.errors import SctmotError
    from sctmot.motion import PREDICTORS, build_predictor
    from sctmot.motion.learned import MOTION_MODELS, LearnedPredictor

    out = {}
    for name in dict.fromkeys(names + list(weights)):
        base, at, own_t = name.partition("@")
        if name in weights:
            out[name] = LearnedPredictor.from_weights(weights[name])
        elif at:  # an analytic predictor fed only the last T frames of each window, e.g. cv@8
            if base not in PREDICTORS:
                raise SctmotError(f"unknown predictor {base!r} in {name!r}; known: {', '.join(PREDICTORS.names())}")
            if base in MOTION_MODELS or not own_t.isdecimal() or int(own_t) < 2:
                raise SctmotError(f"predictor {name!r}: NAME@T needs an analytic predictor and T >= 2")
            out[name] = build_predictor(base, history=int(own_t), horizon=horizon)
            out[name].fixed_history = True
        else:
            if name not in PREDICTORS:
                raise SctmotError(f"unknown predictor {name!r}; known: {', '.join(PREDICTORS.names())}")
            learned = name in MOTION_MODELS  # fixed T from its weights; checked below
            out[name] = build_predictor(name, horizon=horizon, **({} if learned else {"history": history}))
        if out[name].horizon != horizon:
            raise SctmotError(f"predictor {name!r} forecasts {out[name].horizon} frames, --horizon is {horizon}")
        if out[name].history > history:
            raise SctmotError(f"predictor {name!r} needs T={out[name].history} history frames, --history is {history}")
    return out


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
@click.option("--json", "json_out", type=click.Path(path_type=Path), help="Write overall + per-sequence figures.")
@click.option("--plot", type=click.Path(path_type=Path), help="PNG with one frame's history, truth and forecasts.")
@click.option("--plot-seq", help="Sequence to plot (default: the first).")
@click.option("--plot-frame", type=int, help="Target start frame t to plot (default: the most crowded window).")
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
    from sctmot.io.mot import discover_sequences
    from sctmot.io.splits import select_split
    from sctmot.motion.forecast import evaluate_forecast

    names = [n for n in predictors.split(",") if n]
    preds = build_predictors(names, parse_weights(weights), history, horizon)
    seqs = select_split(discover_sequences(gt_root), split)
    result = evaluate_forecast(seqs, preds, history, horizon, progress=True)
    click.echo(format_table(result.overall, f"all {len(seqs)} sequences (T={history}, P={horizon})"))
    if per_sequence:
        for seq, stats in result.per_sequence.items():
            click.echo(format_table(stats, seq))
    if json_out:
        json_out.parent.mkdir(parents=True, exist_ok=True)
        payload = {"history": history, "horizon": horizon, "split": split, **result.to_json()}
        json_out.write_text(json.dumps(payload, indent=2))
        click.echo(f"wrote {json_out}")
    if plot:
        from sctmot.motion.plot import plot_forecast

        seq = next((s for s in seqs if s.name == plot_seq), None) if plot_seq else seqs[0]
        if seq is None:
            from sctmot.errors import SctmotError

            raise SctmotError(f"--plot-seq {plot_seq!r} is not among the selected sequences")
        frame = plot_forecast(seq, preds, plot, history, horizon, plot_frame)
        click.echo(f"wrote {plot} ({seq.name}, frame {frame})")


def format_table(stats: dict, title: str) -> str:
    """A fixed-width table of ADE/FDE per predictor, with the ADE split into own and swarm-shared error."""
    head = f"{'predictor':<14}{'ADE px':>9}{'FDE px':>9}{'ADE norm':>10}{'FDE norm':>10}{'windows':>9}"
    head += f"{'own':>8}{'shared':>8}"
    lines = [title, head]
    for name, s in stats.items():
        lines.append(
            f"{name:<14}{s.ade_px:>9.3f}{s.fde_px:>9.3f}{s.ade_norm:>10.5f}{s.fde_norm:>10.5f}{s.windows:>9d}"
            f"{s.ade_own_px:>8.3f}{s.ade_shared_px:>8.3f}"
        )
    return "\n".join(lines)
