"""``sctmot demo``: simulate a swarm clip, track it with the bundled weights, score it, draw it."""

from __future__ import annotations

from pathlib import Path

import click

from sctmot.cli.options import PathArg


@click.command("demo")
@click.option("--out", type=PathArg(path_type=Path), default=Path("runs/demo"), show_default=True,
              help="Output folder (clip, results, video, metrics, contact sheet).")  # fmt: skip
@click.option("--replay", type=PathArg(path_type=Path), default=None,
              help="Render this ground-truth MOT sequence (or the first of a root) as the clip instead of a "
              "simulated swarm, e.g. ../shared/data/uavswarm/train/UAVSwarm-03.")  # fmt: skip
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Simulation seed.")
@click.option("--frames", type=click.IntRange(2, 100_000), default=150, show_default=True,
              help="Frames to simulate (a --replay keeps its sequence's length).")  # fmt: skip
@click.option("--backend", type=click.Choice(["auto", "torch", "onnxruntime"]), default="auto", show_default=True,
              help="PyTorch, or the ONNX exports through onnxruntime (the export extra; exported once and cached); "
              "auto: onnxruntime when the extra is installed.")  # fmt: skip
def demo(out: Path, replay: Path | None, seed: int, frames: int, backend: str) -> None:
    """Run the whole job on one clip with the bundled weights: simulate (or replay) -> detect -> track -> score.

    Writes OUT/data/<SEQ>/ (the clip), OUT/<SEQ>.txt (MOT results), OUT/<SEQ>.mp4 (annotated video),
    OUT/metrics.json and OUT/sheet.png (six annotated frames), and prints the scores.

    Example: sctmot demo --out runs/demo
    """
    from sctmot.demo import run_demo
    from sctmot.eval.mot_metrics import format_scores
    from sctmot.io.mot import discover_sequences

    if replay is not None:
        if click.get_current_context().get_parameter_source("frames") is not click.core.ParameterSource.DEFAULT:
            raise click.UsageError("--replay renders the sequence at its own length: --frames would not be used")
        discover_sequences(replay)[0].load_gt()  # the replayed gt is checked before anything is drawn
    from sctmot.pipeline import PipelineConfig

    r = run_demo(out, replay, seed, frames, PipelineConfig(backend=backend))
    click.echo(format_scores(r.scores))
    click.echo(f"{r.frames} frames at {r.fps:.1f} fps; wrote {r.results}, {r.video}, {r.metrics}, {r.sheet}")
