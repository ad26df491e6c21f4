"""``sctmot perturb``: seeded perturbed-ground-truth detections ("public detections")."""

from __future__ import annotations

from pathlib import Path

import click

from sctmot.cli.options import dataset_root_option, split_option


@click.command("perturb")
@dataset_root_option("--gt", "gt_root")
@click.option(
    "--out",
    "out_dir",
    required=True,
    type=click.Path(path_type=Path),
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
    from tqdm import tqdm

    from sctmot.detections.perturb import perturb_with_sources, resolve_perturb_config
    from sctmot.io.mot import discover_sequences, write_det
    from sctmot.io.splits import select_split

    cfg = resolve_perturb_config(preset)
    seqs = select_split(discover_sequences(gt_root), split)
    gts = [seq.load_gt() for seq in seqs]  # validate every file before writing anything
    n_gt = n_true = n_fp = n_low = 0
    for seq, gt in tqdm(list(zip(seqs, gts, strict=True)), desc="perturb", unit="seq"):
        det, source = perturb_with_sources(gt, seq.info, cfg, seed)
        write_det(det, out_dir / f"{seq.name}.txt")
        n_gt += int((gt.score != 0).sum())
        n_true += int((source >= 0).sum())
        n_fp += int((source < 0).sum())
        n_low += int((det.score[source >= 0] < 0.5).sum())
    miss = 1 - n_true / n_gt if n_gt else 0.0
    low = n_low / n_true if n_true else 0.0
    click.echo(
        f"wrote {len(seqs)} detection files to {out_dir} (preset {preset}, seed {seed}): "
        f"{n_true + n_fp} detections, miss rate {100 * miss:.1f}% of {n_gt} gt boxes, {n_fp} false positives, "
        f"{100 * low:.1f}% of true detections scored < 0.5"
    )
