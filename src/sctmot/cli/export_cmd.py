"""``sctmot export``: models for deployment (detector, SMTP/EqMotion, appearance branch to ONNX)."""

from __future__ import annotations

from pathlib import Path

import click

from sctmot.cli.options import PathArg, input_size_option, output_file


@click.group("export")
def export() -> None:
    """Export models for other runtimes: ``sctmot export onnx`` (needs ``pip install 'sctmot[export]'``)."""


@export.command("onnx")
@click.option("--weights", default="detector-nano-synthswarm", show_default=True,
              help="A .safetensors file or bundled name: a detector, SMTP/EqMotion or appearance-branch weights "
                   "file (the kind is read from the file).")  # fmt: skip
@click.option("--out", required=True, type=PathArg(dir_okay=False, path_type=Path), callback=output_file,
              help="The .onnx file.")  # fmt: skip
@input_size_option("the weights' own; detectors only")
@click.option("--fp16", is_flag=True, help="float16 weights and activations (float32 inputs and outputs), for GPU "
              "runtimes such as TensorRT; onnxruntime's CPU provider runs it no faster than float32.")  # fmt: skip
def export_onnx(weights: str, out: Path, input_size: tuple[int, int] | None, fp16: bool) -> None:
    """Write a model as ONNX with its settings in the file's `sctmot` metadata.

    \b
    detector:   images (1, 3, H, W) RGB 0-255 -> output (1, A, 5 + C), YOLOX layout;
                run it with `sctmot track SOURCE --detector OUT.onnx`
    smtp:       positions (B, N, T, 2) / image size, mask (B, N) -> forecast (B, N, P, 2); B, N dynamic
    appearance: crops (N, 3, S, S) BGR 0-1 -> parts (N, n, d); N dynamic
    `sctmot track --backend onnxruntime` exports and caches all three itself. TensorRT:
    `trtexec --onnx=OUT.onnx --saveEngine=OUT.engine [--fp16]` (docs/export.md).

    Example: sctmot export onnx --weights smtp --out runs/export/smtp.onnx
    """
    from sctmot.errors import SctmotError
    from sctmot.export.onnx import export_onnx as write
    from sctmot.io.report import check_output_file
    from sctmot.io.weights import resolve_weights

    if out.suffix.lower() != ".onnx":
        raise click.BadParameter(f"{out}: an ONNX file is named *.onnx", param_hint="--out")
    if out.resolve() == resolve_weights(weights).resolve():  # (a .onnx --weights is refused by its reader)
        raise SctmotError(f"--out {out}: is the --weights file itself")
    check_output_file(out, "--out")  # before the export's work
    click.echo(f"wrote {write(weights, out, input_size, fp16)}")
