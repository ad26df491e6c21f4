"""``sctmot bench appearance``: the appearance branch's time per frame next to the detector's."""

from __future__ import annotations

from pathlib import Path

import click

from sctmot.cli.options import PathArg, json_option


@click.command("appearance")
@click.option("--data", required=True, type=PathArg(path_type=Path), help="MOT root with images to sample frames.")
@click.option("--frames", "n_frames", type=click.IntRange(min=1), default=8, show_default=True, help="Frames sampled.")
@click.option("--detector", default=None, help="Detector weights (default: the bundled one).")
@click.option("--appearance", default="appearance-synthswarm", show_default=True, help="Appearance weights.")
@click.option("--uavs", default="5,20,50", show_default=True, help="Comma-separated UAV counts.")
@click.option(
    "--repeats", type=click.IntRange(3, 10_000), default=20, show_default=True, help="Timed calls per figure."
)
@click.option(
    "--threads",
    type=click.IntRange(1, 1024),
    default=1,
    show_default=True,
    help="torch threads of the detector (the appearance branch keeps its own, 1, as in the pipeline).",
)
@json_option("Also write the rows here.")
def bench_appearance(
    data: Path,
    n_frames: int,
    detector: str | None,
    appearance: str,
    uavs: str,
    repeats: int,
    threads: int,
    json_out: Path | None,
) -> None:
    """Median ms per frame of the detector and of the appearance branch at each UAV count (same frames, same
    process), their ratio, and the lower bound of reading appearance off the detector's map.

    Example: sctmot bench appearance --data data/synthswarm/test --json runs/appearance-cost.json
    """
    import torch

    from sctmot.bench.appearance import bench_appearance as run
    from sctmot.bench.appearance import format_cost
    from sctmot.bench.detector import sample_frames
    from sctmot.detectors import build_detector
    from sctmot.io.report import write_json
    from sctmot.models.appearance import load_appearance
    from sctmot.pipeline import DEFAULT_DETECTOR

    torch.set_num_threads(threads)
    try:
        counts = [int(x) for x in uavs.split(",") if x.strip()]
    except ValueError:
        raise click.BadParameter(f"not a comma-separated list of integers: {uavs}", param_hint="--uavs") from None
    if not counts or not all(1 <= n <= 10_000 for n in counts):
        raise click.BadParameter(f"{uavs!r}: UAV counts from 1 to 10000, comma-separated", param_hint="--uavs")
    det = build_detector(detector or DEFAULT_DETECTOR, None)
    rows = run(det, load_appearance(appearance), sample_frames(data, n_frames), counts, repeats)
    click.echo(format_cost(rows))
    if json_out is not None:
        click.echo(f"wrote {write_json(json_out, {'data': str(data), 'appearance': appearance, 'rows': rows})}")
