"""``sctmot track``: run the SCT-MOT tracker on detection files, write MOT results.

Example:
    sctmot track --seqs ../shared/data/uavswarm/train --split uavswarm-val \\
        --detections runs/det-medium --out runs/res-medium
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import click

from sctmot.cli.options import dataset_root_option, set_option, split_option


@click.command("track")
@dataset_root_option(
    "--seqs",
    "seqs_root",
    "Dataset root: a folder of MOTChallenge sequence folders (SEQ/seqinfo.ini), or one sequence.",
)
@click.option(
    "--detections",
    type=click.Path(path_type=Path),
    default=None,
    help="Folder of detection files DET/<SEQ>.txt (frame,-1,x,y,w,h,score,...). "
    "Default: each sequence's own SEQ/det/det.txt.",
)
@click.option("--out", required=True, type=click.Path(path_type=Path), help="Output folder; writes OUT/<SEQ>.txt.")
@click.option(
    "--predictor",
    default=None,
    help="Motion predictor: smtp (default, bundled weights), eqmotion, kalman, cv. Overrides --config.",
)
@click.option(
    "--weights",
    default=None,
    help="Weights file, or a bundled file's name (e.g. smtp-T12), for a learned predictor (default: the "
    "bundled weights/<predictor>.safetensors).",
)
@click.option(
    "--config",
    "config",
    default=None,
    help="TrackerConfig YAML, or a bundled preset name (tracker, tracker-kalman). Default: built-in defaults.",
)
@set_option()
@split_option("Track only this named split of the sequences.")
def track(
    seqs_root: Path,
    detections: Path | None,
    out: Path,
    predictor: str | None,
    weights: str | None,
    config: str | None,
    overrides: tuple[str, ...],
    split: str,
) -> None:
    """Track every sequence of --seqs on its detections with SCT-MOT (paper Sec. III-E).

    Writes OUT/<SEQ>.txt as frame,id,x,y,w,h,score,-1,-1,-1 (score it with ``sctmot eval``).
    """
    from sctmot.config import load_config, parse_overrides, with_overrides
    from sctmot.io.mot import read_sequence_detections
    from sctmot.io.splits import discover_roots
    from sctmot.io.weights import resolve_weights
    from sctmot.tracking import TrackerConfig, shared_predictor
    from sctmot.tracking.sequence import track_sequences

    cfg = with_overrides(load_config(TrackerConfig, config), parse_overrides(overrides, "--set"), "--set")
    if predictor is not None:
        cfg = replace(cfg, predictor=predictor, weights=None)
    if weights is not None:
        cfg = replace(cfg, weights=str(resolve_weights(weights)))
    shared_predictor(cfg.predictor, cfg.weights)  # a bad predictor or weights file fails before any work
    seqs = discover_roots([seqs_root], split, "--seqs")
    frames = track_sequences(seqs, read_sequence_detections(seqs, detections), cfg, out)
    click.echo(f"tracked {len(seqs)} sequence(s), {frames} frames, predictor {cfg.predictor}; results in {out}")
