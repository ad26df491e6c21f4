"""``sctmot eval-detector``: AP50, AP50:95 and recall per size bin of a detector on MOT sequences with images."""

from __future__ import annotations

from pathlib import Path

import click

from sctmot.cli.options import FiniteFloat, input_size_option, json_option, split_option


@click.command("eval-detector")
@click.option(
    "--data", required=True, help="Comma-separated dataset roots of MOTChallenge sequences with img1/ and gt/."
)
@split_option()
@click.option(
    "--weights", required=True, help="Detector .safetensors file or a bundled name (e.g. detector-nano-synthswarm)."
)
@click.option(
    "--low-thresh",
    type=FiniteFloat(0.0, 1.0),
    default=0.1,
    show_default=True,
    help="The tracker's low confidence threshold.",
)
@click.option(
    "--high-thresh",
    type=FiniteFloat(0.0, 1.0),
    default=0.5,
    show_default=True,
    help="The tracker's high confidence threshold.",
)
@click.option(
    "--max-frames", type=click.IntRange(min=1), default=None, help="Evaluate at most this many frames, evenly spaced."
)
@input_size_option()
@click.option("--batch-size", type=click.IntRange(min=1), default=4, show_default=True)
@click.option(
    "--threads", type=click.IntRange(0, 1024), default=1, show_default=True, help="torch CPU threads (0: default)."
)
@json_option("Also write the figures as JSON.")
def eval_detector(
    data: str,
    split: str,
    weights: str,
    low_thresh: float,
    high_thresh: float,
    max_frames: int | None,
    input_size: tuple[int, int] | None,
    batch_size: int,
    threads: int,
    json_out: Path | None,
) -> None:
    """Score detections (confidence >= 0.01, NMS IoU 0.1) against the ground truth.

    AP50 and AP50:95 come from pycocotools over all frames; recall is reported at the tracker's
    low and high thresholds per UAV size bin (sqrt(w*h): <8, 8-16, 16-32, >32 px, and >=8). The
    last row, "nms ceil", is the recall a perfect detector would keep after the model's NMS: in
    dense swarms, overlapping UAVs that no detector with that NMS can all find.

    Example: sctmot eval-detector --data data/synthswarm/test --weights detector-nano-synthswarm --json det.json
    """
    import torch

    from sctmot.eval.detection import format_report, run_detector, summarize
    from sctmot.io.report import write_json
    from sctmot.io.splits import discover_roots, with_images
    from sctmot.models.detector.weights import load_detector

    if low_thresh > high_thresh:
        raise click.BadParameter(f"{low_thresh} is above --high-thresh {high_thresh}", param_hint="--low-thresh")
    if threads:
        torch.set_num_threads(threads)
    seqs = with_images(discover_roots(data, split), "the detector is scored on frames")
    model = load_detector(weights, input_size=input_size)
    report = summarize(
        run_detector(model, seqs, batch_size, max_frames=max_frames),
        {"low": low_thresh, "high": high_thresh},
        nms_iou=model.cfg.nms_iou,
    )
    click.echo(format_report(report, len(seqs), model.cfg.input_size))
    if json_out:
        meta = {"weights": str(weights), "input_size": list(model.cfg.input_size), "data": data, "split": split}
        click.echo(f"wrote {write_json(json_out, report.to_dict() | meta | {'sequences': len(seqs)})}")
