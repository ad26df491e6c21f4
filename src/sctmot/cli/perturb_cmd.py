"""``sctmot perturb``: seeded perturbed-ground-truth detections ("public detections")."""

from __future__ import annotations

from pathlib import Path

import click

from sctmot.cli.options import PathArg, dataset_root_option, split_option
from sctmot.io.report import check_outside


@click.command("perturb")
@dataset_root_option("--gt", "gt_root")
@click.option(
    "--out",
    "out_dir",
    required=True,
    type=PathArg(path_type=Path),
    help="Output folder; writes OUT/<SEQ>.txt as frame,-1,x,y,w,h,score,-1,-1,-1.",
)
@click.option("--seed", required=True, type=click.IntRange(min=0), help="Random seed (with the sequence name).")
@click.option(
    "--preset",
    default="medium",
    show_default=True,
    help="Perturbation strength: easy, medium, hard, or a YAML file overriding medium's PerturbConfig fields.",
)
@split_option("Perturb only this named split of the gt sequences.")
def perturb(gt_root: Path, out_dir: Path, seed: int, preset: str, split: str) -> None:
    """Write seeded perturbed-gt detections for every sequence: centre/size jitter, random, burst and
    tiny-box misses, false positives near and away from targets, and low scores on a share of true boxes.

    \b
    Example:
      sctmot perturb --gt ../shared/data/uavswarm/train --out runs/det-medium --seed 0 --preset medium
    """
    from sctmot.detections.perturb import perturb_sequences, resolve_perturb_config
    from sctmot.io.report import check_output_dir
    from sctmot.io.splits import discover_roots

    seqs = discover_roots([gt_root], split, "--gt")
    for seq in seqs:  # OUT/<SEQ>.txt inside a sequence would replace its gt, det or a frame
        check_outside(Path(out_dir) / f"{seq.name}.txt", seqs, "--out")
    cfg = resolve_perturb_config(preset)
    check_output_dir(out_dir, create=False)  # made once every gt file is read (a bad one leaves no folder)
    stats = perturb_sequences(seqs, out_dir, cfg, seed)
    click.echo(
        f"wrote {stats['sequences']} detection files to {out_dir} (preset {preset}, seed {seed}): "
        f"{stats['detections']} detections, miss rate {100 * stats['miss_rate']:.1f}% of {stats['gt_boxes']} gt "
        f"boxes, {stats['false_positives']} false positives, {100 * stats['low_share']:.1f}% of true detections "
        "scored < 0.5"
    )
