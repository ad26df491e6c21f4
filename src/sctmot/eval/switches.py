"""The identity switches CLEAR MOT counts (IDSW), one event each: where a tracker swaps, fragments or jumps.

An IDSW count says how often identities break, not how. :func:`clear_switches` replays the CLEAR MOT matching
(Bernardin & Stiefelhagen 2008) with TrackEval's conventions on the same preprocessed sequence data
:func:`~sctmot.eval.mot_metrics.evaluate_tables` scores, so its events are exactly the switches in the IDSW
column:

- per frame, gt boxes and tracker boxes are matched one-to-one by the Hungarian algorithm on IoU (pairs below
  0.5 excluded), a pair that continues the match of the previous frame with gt outweighing any IoU gain;
- a match is a switch when its gt was last matched (any number of frames before) to another track.

Each :class:`IdentitySwitch` also says what the new track had been following, which is the question a tracker
developer asks first: ``jump`` (the track was on another UAV: two identities crossed), ``new`` (the track never
matched a UAV before: the old track was lost and a new one started), ``return`` (the track had followed this UAV
before another took over).

Example:
    >>> s = IdentitySwitch("seq", frame=12, gt_id=3, previous_track=7, track=9, track_was_on=5, gap=1)
    >>> s.kind
    'jump'
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

__all__ = ["IdentitySwitch", "clear_switches", "summarize_switches", "write_switches"]

_EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class IdentitySwitch:
    """One IDSW: in ``frame`` the UAV ``gt_id``, last matched to ``previous_track`` ``gap`` frames before, is
    matched to ``track``, which was last matched to ``track_was_on`` (``None``: to no UAV)."""

    sequence: str
    frame: int
    gt_id: int
    previous_track: int
    track: int
    track_was_on: int | None
    gap: int

    @property
    def kind(self) -> str:
        """``jump`` (the track came from another UAV), ``new`` (it had matched none) or ``return`` (this one)."""
        if self.track_was_on is None:
            return "new"
        return "return" if self.track_was_on == self.gt_id else "jump"


def clear_switches(
    data: Mapping[str, Any], gt_ids: np.ndarray, track_ids: np.ndarray, sequence: str, threshold: float = 0.5
) -> list[IdentitySwitch]:
    """The CLEAR MOT identity switches of one sequence.

    Args:
        data: TrackEval's preprocessed sequence data: per timestep ``gt_ids``, ``tracker_ids`` (contiguous
            indices) and ``similarity_scores`` (IoU, gt x tracker).
        gt_ids, track_ids: the original ids of those indices (``gt_ids[i]`` for index ``i``).
        sequence: the name the events carry.
        threshold: the IoU a match needs (CLEAR's 0.5).

    Returns:
        The switches in frame order; as many as TrackEval's CLEAR IDSW for the same data.
    """
    n_gt, n_trk = int(data["num_gt_ids"]), int(data["num_tracker_ids"])
    last_track = np.full(n_gt, -1)  # the track each gt was last matched to, any frame before
    step_track = np.full(n_gt, -1)  # the track each gt was matched to in the last frame with gt and tracks
    last_seen = np.zeros(n_gt, int)  # the timestep of that last match
    track_gt = np.full(n_trk, -1)  # the gt each track was last matched to
    out: list[IdentitySwitch] = []
    for t, (g, k) in enumerate(zip(data["gt_ids"], data["tracker_ids"], strict=True)):
        if len(g) == 0 or len(k) == 0:
            continue  # CLEAR keeps the previous frame's matches across a frame without gt or without tracks
        sim = np.asarray(data["similarity_scores"][t], float)  # (G_t, K_t)
        score = 1000.0 * (k[None, :] == step_track[g][:, None]) + sim
        score[sim < threshold - _EPS] = 0.0
        rows, cols = linear_sum_assignment(-score)
        keep = score[rows, cols] > _EPS
        mg, mk = g[rows[keep]], k[cols[keep]]
        for gi, ki in zip(mg, mk, strict=True):
            if last_track[gi] >= 0 and last_track[gi] != ki:
                was = int(track_gt[ki])
                out.append(
                    IdentitySwitch(
                        sequence,
                        t + 1,
                        int(gt_ids[gi]),
                        int(track_ids[last_track[gi]]),
                        int(track_ids[ki]),
                        None if was < 0 else int(gt_ids[was]),
                        t - int(last_seen[gi]),
                    )  # fmt: skip
                )
        last_track[mg] = mk
        step_track[:] = -1
        step_track[mg] = mk
        last_seen[mg] = t
        track_gt[mk] = mg
    return out


def summarize_switches(switches: list[IdentitySwitch]) -> str:
    """One line: the total and its kinds, e.g. ``12 identity switches: 7 jump, 4 new, 1 return``."""
    kinds = [s.kind for s in switches]
    parts = ", ".join(f"{kinds.count(k)} {k}" for k in ("jump", "new", "return"))
    return f"{len(switches)} identity switches: {parts}"


def write_switches(path: str | Path, switches: list[IdentitySwitch]) -> Path:
    """Write one CSV row per switch (``sequence,frame,gt_id,previous_track,track,kind,track_was_on,gap``;
    ``track_was_on`` empty for ``new``), written beside and renamed into place."""
    from sctmot.io.atomic import atomic_path

    fields = ["sequence", "frame", "gt_id", "previous_track", "track", "kind", "track_was_on", "gap"]
    lines = [",".join(fields)]
    for s in switches:
        row = asdict(s) | {"kind": s.kind}
        lines.append(",".join("" if row[f] is None else str(row[f]) for f in fields))
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return path
