"""Forecast windows from MOTChallenge ground truth (the protocol of ``sctmot forecast``).

Protocol: for every object and every frame ``t`` such that frames
``t-T … t+P-1`` are all observed (consecutive frame numbers), the history is the box centres at
``t-T … t-1`` and the target the centres at ``t … t+P-1``. The swarm context of a window is every
object observed over all T history frames. Windows that share ``t`` are grouped into one
:class:`WindowGroup` (one swarm), so a predictor sees the whole swarm in one call.

Example:
    >>> import numpy as np
    >>> from sctmot.io import MotTable, SeqInfo
    >>> f = np.arange(1, 6)
    >>> gt = MotTable.from_arrays(frame=f, ids=np.ones(5), boxes=np.stack([f, f, 2 + 0 * f, 2 + 0 * f], 1))
    >>> g = extract_windows(gt, SeqInfo("s", 5, 100, 100), history=2, horizon=2)
    >>> [w.frame for w in g], g[0].positions[0].tolist(), g[0].target[0].tolist()
    ([3, 4], [[2.0, 2.0], [3.0, 3.0]], [[4.0, 4.0], [5.0, 5.0]])
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sctmot.io import MotTable, SeqInfo


@dataclass
class WindowGroup:
    """All windows of one sequence that start their target at frame ``frame``.

    Attributes:
        frame: t, the first target frame.
        ids: ``(N,)`` object ids of the swarm context.
        positions: ``(N, T, 2)`` history centres in pixels.
        sizes: ``(N, T, 2)`` history box sizes in pixels.
        target: ``(N, P, 2)`` future centres (NaN where not observed).
        target_mask: ``(N,)`` True where all P future frames are observed (a scored window).
        image_size: ``(W, H)``.
    """

    frame: int
    ids: np.ndarray
    positions: np.ndarray
    sizes: np.ndarray
    target: np.ndarray
    target_mask: np.ndarray
    image_size: tuple[int, int]


def dense_tracks(gt: MotTable, seq_length: int) -> tuple[np.ndarray, np.ndarray]:
    """Tracks as a dense ``(F, K, 4)`` array of (cx, cy, w, h) over frames 1..F, NaN where missing.

    Returns:
        ``(tracks, ids)`` with ``ids`` the ``(K,)`` sorted object ids.
    """
    ids, col = np.unique(gt.ids, return_inverse=True)
    n_frames = max(int(seq_length), int(gt.frame.max()) if len(gt) else 0)
    out = np.full((n_frames, len(ids), 4), np.nan)
    out[gt.frame.astype(int) - 1, col, :2] = gt.centers
    out[gt.frame.astype(int) - 1, col, 2:] = gt.boxes[:, 2:4]
    return out, ids


def _run_ok(observed: np.ndarray, length: int) -> np.ndarray:
    """``ok[s, k]`` is True when frames s .. s+length-1 of object k are all observed; ``(F-length+1, K)``."""
    c = np.concatenate([np.zeros((1, observed.shape[1]), int), np.cumsum(observed, 0)], 0)
    return (c[length:] - c[:-length]) == length


def extract_windows(gt: MotTable, info: SeqInfo, history: int = 8, horizon: int = 12) -> list[WindowGroup]:
    """Every window group of a sequence under the forecast protocol (see module docstring).

    Args:
        gt: the sequence's ground truth.
        info: its seqinfo (image size, length).
        history: T.
        horizon: P.

    Returns:
        Groups in frame order; each has at least one scored window.
    """
    if len(gt) == 0:
        return []
    tracks, ids = dense_tracks(gt, info.seq_length)
    observed = ~np.isnan(tracks[..., 0])  # (F, K)
    n_frames = observed.shape[0]
    hist_ok = _run_ok(observed, history)  # index s = t-T-1 (0-based start of the history)
    fut_ok = _run_ok(observed, horizon)
    groups: list[WindowGroup] = []
    for t0 in range(history, n_frames - horizon + 1):  # t0 = t-1 (0-based first target frame)
        ctx = hist_ok[t0 - history]
        scored = ctx & fut_ok[t0]
        if not scored.any():
            continue
        hist = tracks[t0 - history : t0, ctx].transpose(1, 0, 2)  # (N, T, 4)
        groups.append(
            WindowGroup(
                frame=t0 + 1,
                ids=ids[ctx],
                positions=hist[..., :2],
                sizes=hist[..., 2:],
                target=tracks[t0 : t0 + horizon, ctx, :2].transpose(1, 0, 2),  # (N, P, 2)
                target_mask=scored[ctx],
                image_size=(info.im_width, info.im_height),
            )
        )
    return groups


def pad_groups(groups: list[WindowGroup]) -> dict[str, np.ndarray]:
    """Stack groups into padded batch arrays.

    Returns:
        dict with ``positions`` ``(B, N, T, 2)``, ``sizes``, ``target`` ``(B, N, P, 2)`` (0 where missing),
        ``mask`` ``(B, N)`` (real agents), ``target_mask`` ``(B, N)`` and ``image_size`` ``(B, 2)``.
    """
    b = len(groups)
    n = max(len(g.ids) for g in groups)
    t, p = groups[0].positions.shape[1], groups[0].target.shape[1]
    out = {
        "positions": np.zeros((b, n, t, 2)),
        "sizes": np.zeros((b, n, t, 2)),
        "target": np.zeros((b, n, p, 2)),
        "mask": np.zeros((b, n), bool),
        "target_mask": np.zeros((b, n), bool),
        "image_size": np.array([g.image_size for g in groups], float),
    }
    for i, g in enumerate(groups):
        k = len(g.ids)
        out["positions"][i, :k] = g.positions
        out["sizes"][i, :k] = g.sizes
        out["target"][i, :k] = np.nan_to_num(g.target)
        out["mask"][i, :k] = True
        out["target_mask"][i, :k] = g.target_mask
    return out
