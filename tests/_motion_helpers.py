"""Helpers for the motion tests: tiny model configs and a synthetic swarm written as MOT gt."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sctmot.io import MotTable, SeqInfo, write_gt, write_seqinfo
from sctmot.models.eqmotion import EqMotionConfig
from sctmot.models.smtp import SMTPConfig

TINY_SMTP = {"f": 32, "heads": 4, "embed_dim": 8, "d_out": 32, "decoder_hidden": 64}
TINY_EQ = {"channels": 16, "hidden": 32, "layers": 2}


def tiny_smtp(history: int = 8, horizon: int = 12, **overrides: object) -> SMTPConfig:
    return SMTPConfig(history=history, horizon=horizon, **{**TINY_SMTP, **overrides})


def tiny_eqmotion(history: int = 8, horizon: int = 12) -> EqMotionConfig:
    return EqMotionConfig(history=history, horizon=horizon, **TINY_EQ)


def circling_swarm(seed: int, n_agents: int = 4, n_frames: int = 80, size: tuple[int, int] = (400, 300)) -> MotTable:
    """A formation whose centre circles the image (strongly curved: constant velocity is poor)."""
    rng = np.random.default_rng(seed)
    w, h = size
    k = np.arange(n_frames)
    omega = rng.uniform(0.04, 0.07) * rng.choice([-1, 1])
    phase = rng.uniform(0, 2 * np.pi)
    centre = np.stack([w / 2 + 0.3 * w * np.cos(omega * k + phase), h / 2 + 0.3 * h * np.sin(omega * k + phase)], 1)
    offsets = rng.uniform(-20, 20, (n_agents, 2))
    rows = []
    for i in range(n_agents):
        c = centre + offsets[i]
        rows.append(np.column_stack([k + 1, np.full(n_frames, i + 1), c - 4, np.full((n_frames, 2), 8.0)]))
    a = np.concatenate(rows)
    return MotTable.from_arrays(frame=a[:, 0], ids=a[:, 1], boxes=a[:, 2:6])


def write_swarm_root(root: Path, n_seqs: int = 4, n_frames: int = 80, size: tuple[int, int] = (400, 300)) -> Path:
    """``root/SWARM-xx`` MOT sequences of :func:`circling_swarm`; returns ``root``."""
    for s in range(n_seqs):
        name = f"SWARM-{s:02d}"
        write_seqinfo(SeqInfo(name, n_frames, *size), root / name / "seqinfo.ini")
        write_gt(circling_swarm(s, n_frames=n_frames, size=size), root / name / "gt" / "gt.txt")
    return root
