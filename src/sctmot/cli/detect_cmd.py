"""``sctmot detect``: run the detector over MOT sequences and write MOT detection files.

The output (``DET_DIR/<SEQ>.txt``, ``frame,-1,x,y,w,h,score,-1,-1,-1``) is what ``sctmot track
--detections`` reads, so ``simulate -> detect -> track -> eval`` is the full image pipeline.

Example:
    sctmot detect --seqs data/synthswarm/test --out runs/det-test
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from pathlib import Path

import click
import numpy as np
from tqdm import tqdm

from sctmot.cli.options import dataset_root_option, input_size_option, split_option
from sctmot.io import MotTable, discover_sequences, write_det
from sctmot.io.frames import MotSequenceSource
from sctmot.io.splits import select_split

DEFAULT_DETECTOR = "detector-nano-synthswarm"


def detect_sequence(
    detector, source: Iterable[tuple[int, np.ndarray]], batch: int, min_score: float
) -> MotTable:
    """Detections of every ``(frame, BGR image)`` of ``source`` as a MOT table (ids ``-1``, boxes xywh)."""
    frames: list[int] = []
    boxes: list[np.ndarray] = []
    scores: list[np.ndarray] = []
    pending: list[tuple[int, np.ndarray]] = []

    def flush() -> None:
        for (f, _), d in zip(pending, detector.detect([img for _, img in pending]), strict=True):
            keep = d.scores.numpy() >= min_score
            xyxy = d.boxes.numpy()[keep].astype(np.float64)
            frames.extend([f] * int(keep.sum()))
            boxes.append(np.concatenate([xyxy[:, :2], xyxy[:, 2:] - xyxy[:, :2]], 1))  # (K, 4) xywh
            scores.append(d.scores.numpy()[keep].astype(np.float64))
        pending.clear()

    for f, img in source:
        pending.append((f, img))
        if len(pending) == batch:
            flush()
    if pending:
        flush()
    if not frames:
        return MotTable.empty()
    return MotTable.from_arrays(frames, np.full(len(frames), -1), np.concatenate(boxes), np.concatenate(scores))


@click.command("detect")
@dataset_root_option(
    "--seqs",
    "seqs_root",
    "Dataset root (a folder of MOTChallenge sequence folders with img1/), or one sequence folder.",
)
@click.option("--out", required=True, type=click.Path(path_type=Path), help="Output folder; writes OUT/<SEQ>.txt.")
@click.option(
    "--weights",
    default=DEFAULT_DETECTOR,
    show_default=True,
    help="Detector safetensors file, or the name of a bundled one in sctmot/weights.",
)
@click.option(
    "--min-score",
    type=float,
    default=0.05,
    show_default=True,
    help="Drop detections scored below this (the model itself keeps >= 0.01, the paper's threshold).",
)
@input_size_option()
@click.option("--batch", type=click.IntRange(1, 64), default=4, show_default=True, help="Frames per forward pass.")
@click.option("--threads", type=click.IntRange(1, 256), default=None, help="torch CPU threads (default: torch's).")
@split_option("Named sequence split.")
def detect(
    seqs_root: Path,
    out: Path,
    weights: str,
    min_score: float,
    input_size: tuple[int, int] | None,
    batch: int,
    threads: int | None,
    split: str,
) -> None:
    """Detect UAVs in every frame of every sequence under SEQS and write MOT det files.

    Sequences without an image folder are an error (gt-only data such as the distributed UAVSwarm
    annotations has no frames to detect in: use `sctmot perturb` for public detections instead).
    """
    import torch

    from sctmot.models.detector import load_detector

    if threads:
        torch.set_num_threads(threads)
    seqs = select_split(discover_sequences(seqs_root), split)
    sources = [MotSequenceSource(s.path) for s in seqs]  # validates every image folder before any work
    detector = load_detector(weights, input_size=input_size).fuse_for_inference()
    total = sum(len(s) for s in sources)
    n_det = 0
    with tqdm(total=total, unit="frame", desc="detect") as bar:
        for seq, src in zip(seqs, sources, strict=True):
            bar.set_postfix_str(seq.name)
            table = detect_sequence(detector, _Counting(src, bar), batch, min_score)
            write_det(table, out / f"{seq.name}.txt")
            n_det += len(table)
    click.echo(f"wrote {len(seqs)} detection file(s) to {out} ({n_det} detections, {total} frames)")


class _Counting:
    """Wraps a frame source so the progress bar advances per frame read."""

    def __init__(self, source: MotSequenceSource, bar: tqdm) -> None:
        self.source, self.bar = source, bar

    def __iter__(self) -> Iterator[tuple[int, np.ndarray]]:
        for item in self.source:
            yield item
            self.bar.update(1)
