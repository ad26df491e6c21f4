"""``sctmot bench simulator``: SynthSwarm rendering speed in frames/s per core."""

from __future__ import annotations

from pathlib import Path

import click

from sctmot.cli.options import json_option


@click.command("simulator")
@click.option("--preset", default="synthswarm", show_default=True, help="Simulator preset whose scenes are drawn.")
@click.option("--size", default="640x384", show_default=True, metavar="WxH", help="Frame size.")
@click.option("--frames", type=click.IntRange(1, 100_000), default=150, show_default=True, help="Frames per sequence.")
@click.option("--sequences", type=click.IntRange(1, 10_000), default=8, show_default=True, help="Sequences drawn.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Seed of the benchmark scenes.")
@click.option(
    "--uavs",
    type=click.IntRange(1, 10_000),
    default=None,
    help="Force this many UAVs per sequence (default: the preset's 2-40 range).",
)
@json_option("Also write the result as JSON to this file.")
def bench_simulator(
    preset: str, size: str, frames: int, sequences: int, seed: int, uavs: int | None, json_out: Path | None
) -> None:
    """Time SynthSwarm rendering (one OpenCV thread; frames / process CPU time; target >= 50 frames/s/core).

    Example: sctmot bench simulator --size 640x384 --json sim_bench.json
    """
    from sctmot.bench.simulator import bench_simulator as run
    from sctmot.io.frames import parse_size

    r = run(preset=preset, size=parse_size(size), frames=frames, sequences=sequences, seed=seed, n_uav=uavs)
    ms = r["ms_per_frame"]
    click.echo(f"SynthSwarm {r['preset']} {r['size']}: {r['frames']} frames, {r['mean_uavs']:.1f} UAVs/sequence")
    click.echo(f"  render + JPEG   {r['fps_per_core']:8.1f} frames/s per core")
    click.echo(f"  render only     {r['render_fps_per_core']:8.1f} frames/s per core")
    click.echo(f"  incl. setup     {r['fps_with_scene_setup_per_core']:8.1f} frames/s per core")
    click.echo(f"  ms/frame: render {ms['render']:.2f}, jpeg {ms['jpeg']:.2f}, scene setup {ms['scene_setup']:.2f}")
    click.echo(f"  wall clock      {r['wall_fps']:8.1f} frames/s ({r['machine']})")
    if json_out is not None:
        from sctmot.io.report import write_json

        click.echo(f"wrote {write_json(json_out, r)}")
