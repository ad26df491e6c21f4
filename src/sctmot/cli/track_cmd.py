"""``sctmot track``: run the SCT-MOT tracker on detection files, write MOT results.

Example:
    sctmot track --seqs ../shared/data/uavswarm/train --split uavswarm-val \\
        --detections runs/det-medium --out runs/res-medium
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import click
from tqdm import tqdm

from sctmot.cli.options import dataset_root_option, set_option, split_option
from sctmot.config import load_config, parse_overrides, with_overrides
from sctmot.errors import SctmotError
from sctmot.io import discover_sequences, read_det, write_results
from sctmot.io.splits import select_split
from sctmot.io.weights import resolve_weights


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
    "bundled weights, weights/<predictor>-tracker.safetensors where shipped, else weights/<predictor>.safetensors).",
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
    from sctmot.tracking import SCTTracker, TrackerConfig, build_track_predictor
    from sctmot.tracking.sequence import frame_arrays, track_frames

    cfg = with_overrides(load_config(TrackerConfig, config), parse_overrides(overrides, "--set"), "--set")
    if predictor is not None:
        cfg = replace(cfg, predictor=predictor, weights=None)
    if weights is not None:
        cfg = replace(cfg, weights=str(resolve_weights(weights)))
    model = build_track_predictor(cfg.predictor, cfg.weights)
    seqs = select_split(discover_sequences(seqs_root), split)
    dets = {}
    for seq in seqs:  # read and validate everything before the long part starts
        path = seq.det_path if detections is None else detections / f"{seq.name}.txt"
        if not path.is_file():
            raise SctmotError(f"{path}: no detection file for sequence {seq.name}")
        dets[seq.name] = read_det(path, seq.info)
    total = sum(s.info.seq_length for s in seqs)
    with tqdm(total=total, desc="track", unit="frame", leave=False) as bar:
        for seq in seqs:
            tracker = SCTTracker(cfg, (seq.info.im_width, seq.info.im_height), predictor=model)
            res, _ = track_frames(tracker, frame_arrays(dets[seq.name], seq.info.seq_length), bar.update)
            write_results(res, out / f"{seq.name}.txt")
    click.echo(f"tracked {len(seqs)} sequence(s), {total} frames, predictor {cfg.predictor}; results in {out}")
