"""``sctmot eval-detector``: AP50, AP50:95 and recall per size bin of a detector on MOT sequences with images."""

from __future__ import annotations

import json
from pathlib import Path

import click

from sctmot.cli.options import input_size_option, split_option


@click.command("eval-detector")
@click.option(
    "--data", required=True, help="Comma-separated dataset roots of MOTChallenge sequences with img1/ and gt/."
)
@split_option()
@click.option(
    "--weights", required=True, help="Detector .safetensors file or a bundled name (e.g. detector-nano-synthswarm)."
)
@click.option(
    "--low-thresh", type=float, default=0.1, show_default=True, help="The tracker's low confidence threshold."
)
@click.option(
    "--high-thresh", type=float, default=0.5, show_default=True, help="The tracker's high confidence threshold."
)
@click.option(
    "--max-frames", type=click.IntRange(min=1), default=None, help="Evaluate at most this many frames, evenly spaced."
)
@input_size_option()
@click.option("--batch-size", type=click.IntRange(min=1), default=4, show_default=True)
@click.option(
    "--threads", type=click.IntRange(min=0), default=1, show_default=True, help="torch CPU threads (0: default)."
)
@click.option(
    "--json", "json_out", type=click.Path(path_type=Path), default=None, help="Also write the figures as JSON."
)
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

    from sctmot.io.mot import discover_sequences
    from sctmot.io.splits import select_split
    from sctmot.models.detector.evaluate import SIZE_BINS, run_detector, summarize
    from sctmot.models.detector.weights import load_detector
    from sctmot.train.detector import check_sequences

    if threads:
        torch.set_num_threads(threads)
    seqs = []
    for root in [r for r in data.split(",") if r]:
        seqs += select_split(discover_sequences(root), split)
    seqs = check_sequences(seqs)
    model = load_detector(weights, input_size=input_size)
    report = summarize(
        run_detector(model, seqs, batch_size, max_frames=max_frames),
        {"low": low_thresh, "high": high_thresh},
        nms_iou=model.cfg.nms_iou,
    )
    size = "x".join(map(str, model.cfg.input_size))
    click.echo(f"{len(seqs)} sequences, {report.frames} frames, {report.num_gt} UAVs, input {size}")
    click.echo(f"AP50 {report.ap50:.4f}   AP50:95 {report.ap50_95:.4f}")
    groups = [*SIZE_BINS, ">=8", "all"]
    click.echo("recall        " + "".join(f"{g:>8}" for g in groups))
    click.echo("gt count      " + "".join(f"{report.counts[g]:>8d}" for g in groups))
    for name, row in report.recall.items():
        click.echo(f"{name:<14}" + "".join(f"{row[g]:>8.3f}" for g in groups))
    ceiling_name = f"nms ceil@{model.cfg.nms_iou:g}"
    click.echo(f"{ceiling_name:<14}" + "".join(f"{report.nms_ceiling[g]:>8.3f}" for g in groups))
    if json_out:
        json_out.parent.mkdir(parents=True, exist_ok=True)
        d = report.to_dict() | {
            "weights": str(weights),
            "input_size": list(model.cfg.input_size),
            "data": data,
            "split": split,
            "sequences": len(seqs),
        }
        json_out.write_text(json.dumps(d, indent=2) + "\n")
        click.echo(f"wrote {json_out}")
