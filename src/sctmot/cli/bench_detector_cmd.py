"""``sctmot bench detector``: detector frames/s at batch 1 and GFLOP/s vs a large matmul, in one run."""

from __future__ import annotations

import json
from pathlib import Path

import click

from sctmot.cli.options import input_size_option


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
@click.option("--iters", type=click.IntRange(min=1), default=30, show_default=True, help="Timed frames (median).")
@click.option(
    "--threads", type=click.IntRange(min=0), default=2, show_default=True, help="torch CPU threads (0: default)."
)
@click.option(
    "--matmul-size",
    type=click.IntRange(min=64),
    default=2048,
    show_default=True,
    help="Side of the square fp32 matmul used as the reference.",
)
@click.option("--device", default="cpu", show_default=True, help="cpu or cuda.")
@click.option(
    "--data",
    default=None,
    help="Time the whole detect() (letterbox, forward, NMS) on evenly spaced frames of these MOT sequences "
    "(a dataset root or one sequence) instead of on a random frame.",
)
@click.option(
    "--json", "json_out", type=click.Path(path_type=Path), default=None, help="Also write the results as JSON."
)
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

    from sctmot.models.detector.bench import bench_detector as run
    from sctmot.models.detector.model import Detector, DetectorConfig
    from sctmot.models.detector.weights import load_detector

    if threads:
        torch.set_num_threads(threads)
    if weights:
        models = {weights: load_detector(weights, input_size=input_size)}
    else:
        size = input_size or (640, 384)
        models = {p: Detector(DetectorConfig.preset(p, input_size=size)) for p in presets.split(",") if p}
    frames = _frames(data, iters + 5) if data else None
    source = f"{len(frames)} frames of {data}" if frames else "a random frame"
    click.echo(f"timed on {source}, batch 1, {threads or 'default'} threads")
    rows = []
    click.echo(f"{'model':<28}{'input':>10}{'ms':>9}{'fps':>8}{'GFLOP':>8}{'GFLOP/s':>9}{'matmul':>9}{'frac':>7}")
    for name, model in models.items():
        size = tuple(model.cfg.input_size)
        r = run(model, size, iters=iters, device=device, matmul_size=matmul_size, frames=frames)
        rows.append(
            {
                "model": name,
                "input": list(size),
                "ms": r.ms_per_frame,
                "fps": r.fps,
                "gflop_per_frame": r.gflops_per_frame,
                "achieved_gflops": r.achieved_gflops,
                "matmul_gflops": r.matmul_gflops,
                "fraction": r.fraction,
                "threads": r.threads,
                "device": device,
                "frames": data or "random",
            }
        )
        click.echo(
            f"{name:<28}{'x'.join(map(str, size)):>10}{r.ms_per_frame:>9.1f}{r.fps:>8.1f}{r.gflops_per_frame:>8.2f}"
            f"{r.achieved_gflops:>9.1f}{r.matmul_gflops:>9.1f}{r.fraction:>7.2f}"
        )
    if json_out:
        json_out.parent.mkdir(parents=True, exist_ok=True)
        json_out.write_text(json.dumps(rows, indent=2) + "\n")
        click.echo(f"wrote {json_out}")


def _frames(root: str, n: int) -> list:
    """``n`` evenly spaced frames of the MOT sequences under ``root``, read into memory."""
    from sctmot.io.frames import read_image
    from sctmot.io.mot import discover_sequences
    from sctmot.train.detector import check_sequences

    seqs = check_sequences(discover_sequences(root))
    paths = [s.image_path(f) for s in seqs for f in range(1, s.info.seq_length + 1)]
    step = max(len(paths) // n, 1)
    return [read_image(p) for p in paths[::step][:n]]
