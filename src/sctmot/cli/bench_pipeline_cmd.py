"""``sctmot bench pipeline``: the paper's Table 7 protocol on one detector (pipeline vs every baseline tracker)."""

from __future__ import annotations

from pathlib import Path

import click

from sctmot.bench import DEFAULT_TRACKERS
from sctmot.cli.options import PathArg, appearance_options, json_option, set_option, split_option, with_appearance
from sctmot.errors import SctmotError
from sctmot.io.report import check_not_an_input


@click.command("pipeline")
@click.option("--data", required=True, type=PathArg(path_type=Path),
              help="Root of the scored MOT sequences, with images and gt (e.g. data/synthswarm/test).")  # fmt: skip
@click.option("--out", required=True, type=PathArg(path_type=Path), help="Folder for the detection files.")
@click.option("--trackers", default=DEFAULT_TRACKERS, show_default=True, help="Comma-separated tracker specs.")
@split_option("Named split of --data.")
@click.option("--config", default=None, help="Pipeline or tracker YAML (detector and the sctmot rows' settings).")
@set_option("the pipeline config")
@click.option("--tune-on", type=PathArg(path_type=Path), default=None,
              help="Root of training sequences with images: also a tuned row per tracker, searched on the "
              "detector's output there (never on the scored sequences).")  # fmt: skip
@click.option("--tune-seqs", type=click.IntRange(min=1), default=8, show_default=True,
              help="Training sequences used for tuning (evenly spread).")  # fmt: skip
@appearance_options
@json_option("Write rows + speed here.")
def bench_pipeline(
    data: Path,
    out: Path,
    trackers: str,
    split: str,
    config: str | None,
    overrides: tuple[str, ...],
    tune_on: Path | None,
    tune_seqs: int,
    appearance: str | None,
    no_appearance: bool,
    json_out: Path | None,
) -> None:
    """Run the detector once over --data, every tracker on its output (default and tuned), and print HOTA,
    DetA, AssA, MOTA, IDF1, IDSW, FP, FN with each tracker's time, and the pipeline's frames/s next to the
    detector's alone (both measured in this run; the pipeline's as detector + tracker time, frame after frame,
    while `sctmot track` overlaps the two). Every model runs in PyTorch here, whatever --set backend says.

    Example: sctmot bench pipeline --data data/synthswarm/test --out runs/table7 --tune-on data/synthswarm/train
    """
    from sctmot.bench.pipeline import run_pipeline_bench
    from sctmot.config import config_path, parse_overrides
    from sctmot.io.report import check_output_dir, write_json
    from sctmot.pipeline import load_pipeline_config

    check_not_an_input(json_out, "--json", [config_path(config) if config else None])
    cfg = load_pipeline_config(config, parse_overrides(overrides, "--set"), "--set")
    cfg = with_appearance(cfg, appearance, no_appearance)
    cfg.check()
    for root in (data, tune_on):
        if root is not None and Path(root).resolve() in (Path(out).resolve(), *Path(out).resolve().parents):
            raise SctmotError(f"--out {out}: is inside the dataset {root}; write the run elsewhere")
    check_output_dir(out)
    report = run_pipeline_bench(data, out, split, trackers, cfg, tune_on, tune_seqs)
    click.echo(report.format())
    if json_out is not None:
        click.echo(f"wrote {write_json(json_out, report.to_json())}")
