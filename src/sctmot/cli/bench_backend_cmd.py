"""``sctmot bench backend``: SCT-MOT and baseline trackers on the same detections, one table.

Example:
    sctmot perturb --gt ../shared/data/uavswarm/train --split uavswarm-val --preset medium --seed 0 \\
        --out runs/det-medium
    sctmot bench backend --gt ../shared/data/uavswarm/train --split uavswarm-val --detections runs/det-medium \\
        --trackers sctmot,sctmot+kalman,bytetrack,ocsort --tune-on ../shared/data/uavswarm/train --json bench.json
"""

from __future__ import annotations

from pathlib import Path

import click

from sctmot.bench import DEFAULT_TRACKERS
from sctmot.cli.options import PathArg, json_option, set_option, split_option
from sctmot.config import comma_names
from sctmot.io.report import check_not_an_input


@click.command("backend")
@click.option("--gt", "gt_root", required=True, type=PathArg(path_type=Path), help="Dataset root with gt.")
@click.option(
    "--detections",
    required=True,
    type=PathArg(path_type=Path),
    help="Folder of detection files DET/<SEQ>.txt (e.g. from sctmot perturb).",
)
@click.option("--trackers", default=DEFAULT_TRACKERS, show_default=True, help="Comma-separated tracker specs.")
@split_option("Gt split to score.")
@click.option("--config", default=None, help="TrackerConfig YAML or preset name for the sctmot rows.")
@set_option("the sctmot rows' TrackerConfig")
@click.option(
    "--weights",
    multiple=True,
    help="NAME=PATH: weights for learned predictor NAME (smtp, eqmotion) in every sctmot row (PATH may name a "
    "bundled file, e.g. smtp-T12); a bare PATH is for the model kind stored in it. Default: the bundled "
    "weights/<name>.safetensors. Repeatable.",
)
@click.option(
    "--tune-on",
    type=PathArg(path_type=Path),
    default=None,
    help="Training gt root: also add a tuned row per tracker (small grid search on its uavswarm-train split).",
)
@click.option(
    "--tune-presets", default="easy,medium,hard", show_default=True, help="Perturb presets the tuning averages over."
)
@click.option(
    "--tune-seqs", type=click.IntRange(min=1), default=8, show_default=True, help="Training sequences used for tuning."
)
@click.option(
    "--params-from",
    type=PathArg(path_type=Path),
    multiple=True,
    help="Reuse the tuned parameters stored in earlier --json files instead of tuning (repeatable; later wins).",
)
@json_option("Write rows + notes here.")
def bench_backend(
    gt_root: Path,
    detections: Path,
    trackers: str,
    split: str,
    config: str | None,
    overrides: tuple[str, ...],
    weights: tuple[str, ...],
    tune_on: Path | None,
    tune_presets: str,
    tune_seqs: int,
    params_from: tuple[Path, ...],
    json_out: Path | None,
) -> None:
    """Run every tracker on the same detections in one process and print HOTA, DetA, AssA, MOTA, IDF1,
    IDSW, FP, FN and back-end time per frame with its ratio to ByteTrack."""
    from sctmot.bench.backend import load_tuned, run_backend
    from sctmot.config import config_path, load_config, parse_overrides, with_overrides
    from sctmot.errors import SctmotError
    from sctmot.io.mot import discover_sequences
    from sctmot.io.report import write_json
    from sctmot.io.weights import load_weights, resolve_weights
    from sctmot.motion.learned import is_learned
    from sctmot.motion.specs import parse_weight_specs
    from sctmot.tracking import TrackerConfig

    base = with_overrides(load_config(TrackerConfig, config), parse_overrides(overrides, "--set"), "--set").check()
    inputs = [*(Path(detections).glob("*.txt") if Path(detections).is_dir() else []), *params_from]
    inputs += [config_path(config) if config else None, *(p for _, p in parse_weight_specs(weights).items())]
    seqs = [*discover_sequences(gt_root), *(discover_sequences(tune_on) if tune_on else [])]
    check_not_an_input(json_out, "--json", inputs, seqs)
    weight_files = {name: str(resolve_weights(path)) for name, path in parse_weight_specs(weights).items()}
    for name, path in weight_files.items():  # each file must hold the predictor it is given for, like track's
        if not is_learned(name):
            raise SctmotError(f"--weights {name}={path}: {name!r} is not a learned predictor (smtp, eqmotion)")
        load_weights(path, kinds=[name])
    report = run_backend(
        gt_root,
        detections,
        trackers,
        split,
        base,
        weight_files,
        tune_on=tune_on,
        tune_presets=_presets(tune_presets),
        tune_seqs=tune_seqs,
        tuned=load_tuned(params_from) if params_from else None,
    )
    click.echo(report.format())
    if json_out is not None:
        click.echo(f"wrote {write_json(json_out, report.to_json())}")


def _presets(text: str) -> list[str]:
    """``--tune-presets``: at least one perturb preset name (a tuning averaged over none would be NaN)."""
    return comma_names(text, "--tune-presets", "easy,medium,hard or a YAML")
