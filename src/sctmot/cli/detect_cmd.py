"""``sctmot detect``: run the detector over MOT sequences and write MOT detection files.

The output (``DET_DIR/<SEQ>.txt``, ``frame,-1,x,y,w,h,score,-1,-1,-1``) is what ``sctmot track
--detections`` reads, so ``simulate -> detect -> track -> eval`` is the full image pipeline.

Example:
    sctmot detect --seqs data/synthswarm/test --out runs/det-test
"""

from __future__ import annotations

from pathlib import Path

import click

from sctmot.cli.options import FiniteFloat, PathArg, dataset_root_option, input_size_option, split_option
from sctmot.io.report import check_outside
from sctmot.pipeline import DEFAULT_DETECTOR


@click.command("detect")
@dataset_root_option(
    "--seqs",
    "seqs_root",
    "Dataset root (a folder of MOTChallenge sequence folders with img1/), or one sequence folder.",
)
@click.option("--out", required=True, type=PathArg(path_type=Path), help="Output folder; writes OUT/<SEQ>.txt.")
@click.option(
    "--weights",
    default=None,
    help=f"Detector safetensors file, or the name of a bundled one in sctmot/weights. Default: {DEFAULT_DETECTOR}.",
)
@click.option(
    "--detector",
    default=None,
    help="Another detector instead of --weights: an .onnx file (YOLO-style output, onnxruntime) or an ultralytics "
    ".pt file.",
)
@click.option(
    "--min-score",
    type=FiniteFloat(0.0, 1.0),
    default=0.05,
    show_default=True,
    help="Drop detections scored below this (the model itself keeps >= 0.01, the paper's threshold).",
)
@input_size_option()
@click.option("--batch", type=click.IntRange(1, 64), default=4, show_default=True, help="Frames per forward pass.")
@click.option("--threads", type=click.IntRange(1, 256), default=None, help="CPU threads (default: one per core).")
@click.option(
    "--backend",
    type=click.Choice(["auto", "torch", "onnxruntime"]),
    default="auto",
    show_default=True,
    help="Run --weights in PyTorch or from its ONNX export through onnxruntime (exported once and cached; the "
    "export extra; one frame per call, --batch does not apply; same boxes to 1e-4 px). auto: onnxruntime when the "
    "export extra is installed and the weights are unfused, else torch.",
)
@split_option("Named sequence split.")
def detect(
    seqs_root: Path,
    out: Path,
    weights: str | None,
    detector: str | None,
    min_score: float,
    input_size: tuple[int, int] | None,
    batch: int,
    threads: int | None,
    backend: str,
    split: str,
) -> None:
    """Detect UAVs in every frame of every sequence under SEQS and write MOT det files.

    Sequences without an image folder are an error (gt-only data such as the distributed UAVSwarm
    annotations has no frames to detect in: use `sctmot perturb` for public detections instead).
    """
    import torch

    from sctmot.detectors import build_detector
    from sctmot.export import runtime
    from sctmot.io.frames import MotSequenceSource
    from sctmot.io.report import check_output_dir
    from sctmot.io.splits import discover_roots
    from sctmot.models.detector import load_detector
    from sctmot.pipeline import detect_sequences

    if detector is not None and weights is not None:
        raise click.UsageError(f"--detector {detector} runs instead of --weights {weights}: give one of them")
    weights = weights or DEFAULT_DETECTOR
    if threads:
        torch.set_num_threads(threads)
    seqs = discover_roots([seqs_root], split, "--seqs")
    for seq in seqs:  # OUT/<SEQ>.txt inside a sequence would replace its gt, det or a frame
        check_outside(Path(out) / f"{seq.name}.txt", seqs, "--out")
    sources = [MotSequenceSource(s.path) for s in seqs]  # every image folder checked before the detector loads
    check_output_dir(out)
    if detector is None and runtime.detector_on_onnx(backend, weights):
        from sctmot.detectors import OnnxDetector

        model = OnnxDetector(runtime.onnx_detector(weights, input_size), threads=threads or 0)
    elif detector is None:
        model = load_detector(weights, input_size=input_size).fuse_for_inference()
        if model.cfg.fusion != "identity":
            click.echo(f"note: {weights} has a {model.cfg.fusion} fusion module; detect sees no tracks, so it adds "
                       "nothing here (sctmot track runs it with the tracker's priors)", err=True)  # fmt: skip
    else:
        model = build_detector(detector, input_size)
    n_det, total = detect_sequences(model, sources, out, batch, min_score)
    click.echo(f"wrote {len(seqs)} detection file(s) to {out} ({n_det} detections, {total} frames)")
