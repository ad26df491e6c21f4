"""``sctmot eval-appearance``: association top-1 of appearance weights on ground-truth clips."""

from __future__ import annotations

from pathlib import Path

import click

from sctmot.cli.options import json_option, split_option


@click.command("eval-appearance")
@click.option("--data", required=True, help="Comma-separated dataset roots of MOT sequences with img1/ and gt/.")
@split_option()
@click.option(
    "--weights",
    "weights",
    multiple=True,
    help="Appearance weights (a path or a bundled name); repeatable. Default: appearance-synthswarm.",
)
@click.option("--untrained", is_flag=True, help="Add a row for the first weights' architecture at random init.")
@click.option(
    "--clips", type=click.IntRange(1, 100_000), default=200, show_default=True, help="Clips drawn (fixed seed)."
)
@click.option("--clip", "length", type=click.IntRange(2, 1000), default=16, show_default=True, help="Frames per clip.")
@click.option("--max-ids", type=click.IntRange(1, 65_536), default=16, show_default=True, help="Identities per clip.")
@click.option(
    "--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Seed of the clip draw and the box jitter."
)
@click.option("--threads", type=click.IntRange(1, 1024), default=1, show_default=True, help="torch CPU threads.")
@json_option("Also write the rows as JSON.")
def eval_appearance(
    data: str,
    split: str,
    weights: tuple[str, ...],
    untrained: bool,
    clips: int,
    length: int,
    max_ids: int,
    seed: int,
    threads: int,
    json_out: Path | None,
) -> None:
    """Share of tracklets whose own detection ranks first by appearance, on clips of the ground truth.

    For each clip of --clip frames (up to --max-ids identities, gt boxes jittered like a detector's), every
    identity detected at frame t with earlier frames is pooled by the posture attention over those frames and
    ranked against the frame's detections by part-wise cosine similarity. Columns: all trials, per UAV size bin
    (sqrt(w h) of its box) and homogeneous vs mixed airframe swarms; the chance row ranks at random.

    Example: sctmot eval-appearance --data data/synthswarm/val --untrained --json runs/top1.json
    """
    import torch

    from sctmot.eval.association import evaluate_appearance, format_top1
    from sctmot.io.report import write_json
    from sctmot.io.splits import discover_roots, with_images
    from sctmot.models.appearance import APPEARANCES, load_appearance

    torch.set_num_threads(threads)
    seqs = with_images(discover_roots(data, split, "--data"), "appearance is scored on crops of the frames")
    models = {w: load_appearance(w) for w in (weights or ("appearance-synthswarm",))}
    if untrained:
        torch.manual_seed(seed)
        models["untrained (random init)"] = APPEARANCES.build("homa", next(iter(models.values())).config).eval()
    rows = evaluate_appearance(models, seqs, clips, length, max_ids, seed=seed)
    click.echo(format_top1(rows))
    if json_out is not None:
        write_json(json_out, {"data": data, "split": split, "clips": clips, "clip": length, "rows": rows})
        click.echo(f"wrote {json_out}")
