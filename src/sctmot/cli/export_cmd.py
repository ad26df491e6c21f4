"""``sctmot export``: models for deployment (the detector to ONNX)."""

from __future__ import annotations

from pathlib import Path

import click

from sctmot.cli.options import input_size_option


@click.group("export")
def export() -> None:
    """Export models for other runtimes: ``sctmot export onnx`` (needs ``pip install 'sctmot[export]'``)."""


@export.command("onnx")
@click.option("--weights", default="detector-nano-synthswarm", show_default=True,
              help="Detector weights: a .safetensors file or a bundled name.")  # fmt: skip
@click.option("--out", required=True, type=click.Path(dir_okay=False, path_type=Path), help="The .onnx file.")
@input_size_option("the weights' own")
def export_onnx(weights: str, out: Path, input_size: tuple[int, int] | None) -> None:
    """The detector as an ONNX graph with YOLOX-style output (boxes, objectness, classes) and its pre- and
    post-processing settings in the metadata; run it with `sctmot track SOURCE --detector OUT.onnx`.

    Example: sctmot export onnx --out runs/detector.onnx
    """
    from sctmot.export.onnx import export_detector

    click.echo(f"wrote {export_detector(weights, out, input_size)}")
