"""Shared fixtures: the real UAVSwarm gt (skipped when absent) and a writer of small MOT sequences."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from sctmot.io import MotTable, SeqInfo, write_gt, write_seqinfo

REPO_ROOT = Path(__file__).resolve().parents[1]
UAVSWARM_TRAIN = REPO_ROOT.parent / "shared" / "data" / "uavswarm" / "train"


@pytest.fixture(scope="session")
def uavswarm_root() -> Path:
    """``<repo>/../shared/data/uavswarm/train`` (36 real gt-only sequences); skips the test when missing."""
    if not (UAVSWARM_TRAIN.is_dir() and any(UAVSWARM_TRAIN.glob("*/seqinfo.ini"))):
        pytest.skip(f"UAVSwarm gt not found at {UAVSWARM_TRAIN}")
    return UAVSWARM_TRAIN


WriteSeq = Callable[..., Path]


@pytest.fixture
def write_mot_seq(tmp_path: Path) -> WriteSeq:
    """Factory writing ``ROOT/NAME/{seqinfo.ini, gt/gt.txt}``; returns the sequence folder.

    Call as ``write_mot_seq(gt_table, name="S1", seq_length=None, size=(320, 240), root=tmp_path/"gt",
    gt_text=None)``: ``seq_length`` defaults to the last gt frame, ``gt_text`` writes raw text instead of
    the table (for malformed-file tests).

    Example:
        ``seq = write_mot_seq(MotTable.from_arrays([1], [1], [[0, 0, 5, 5]]))``
    """

    def write(
        gt: MotTable | None = None,
        name: str = "S1",
        seq_length: int | None = None,
        size: tuple[int, int] = (320, 240),
        root: Path | None = None,
        gt_text: str | None = None,
    ) -> Path:
        seq = (root or tmp_path / "gt") / name
        gt = gt if gt is not None else MotTable.empty()
        if seq_length is None:
            seq_length = max(int(gt.frame.max()) if len(gt) else 1, 1)
        write_seqinfo(SeqInfo(name, seq_length, size[0], size[1]), seq / "seqinfo.ini")
        if gt_text is None:
            write_gt(gt, seq / "gt" / "gt.txt")
        else:
            (seq / "gt").mkdir(parents=True, exist_ok=True)
            (seq / "gt" / "gt.txt").write_text(gt_text)
        return seq

    return write
