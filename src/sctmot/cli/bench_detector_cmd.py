"""``sctmot bench detector``: detector frames/s at batch 1 and GFLOP/s vs a large matmul, in one run."""

from __future__ import annotations

from pathlib import Path

import click

from sctmot.cli.options import check_device, input_size_option, json_option


@click.command("detector")
@click.option(
    "--preset",
    "presets",
    default="nano,tiny",
    show_default=True,
    help="Comma-separated presets (nano, tiny, s) timed with random weights.",
)
@click.option("--weights", default=None, help="Time this weights file (or bundled name) instead of presets.")
@input_size_option("the weights' own with --weights, 640x384 for presets")
@click.option("--iters", type=click.IntRange(1, 10_000), default=30, show_default=True, help="Timed frames (median).")
@click.option(
    "--threads", type=click.IntRange(0, 1024), default=2, show_default=True, help="torch CPU threads (0: default)."
)
@click.option(
    "--matmul-size",
    type=click.IntRange(64, 8192),  # 8192: 768 MiB of operands, a TFLOP a product
    default=2048,
    show_default=True,
    help="Side of the square fp32 matmul used as the reference.",
)
@click.option("--device", default="cpu", show_default=True, callback=check_device, help="cpu, cuda or cuda:N.")
@click.option(
    "--data",
    default=None,
    help="Time the whole detect() (letterbox, forward, NMS) on evenly spaced frames of these MOT sequences "
    "(a dataset root or one sequence) instead of on a random frame.",
)
@json_option("Also write the results as JSON.")
def bench_detector(
    presets: str,
    weights: str | None,
    input_size: tuple[int, int] | None,
    iters: int,
    threads: int,
    matmul_size: int,
    device: str,
    data: str | None,
    json_out: Path | None,
) -> None:
    """Median frames/s of forward + post-processing (BatchNorm folded, channels_last on CPU) at batch 1.

    Achieved GFLOP/s = counted FLOPs / time, next to a square fp32 matmul measured in the same run.

    A random frame is the pessimistic case for NMS (every anchor passes the 0.01 threshold); --data times real
    frames (loaded into memory first).

    Example: sctmot bench detector --preset nano,tiny --input 640x384 --json bench.json
    """
    import torch

    from sctmot.bench.detector import bench_models, format_rows
    from sctmot.io.report import write_json

    if threads:
        torch.set_num_threads(threads)
    rows, source = bench_models(presets, weights, input_size, iters, device, matmul_size, data)
    click.echo(f"timed on {source}, batch 1, {threads or 'default'} threads")
    click.echo(format_rows(rows))
    if json_out:
        click.echo(f"wrote {write_json(json_out, rows)}")
