"""Forecasting benchmark: ADE/FDE of motion predictors over the windows of MOT ground truth.

ADE is the mean L2 error over the P steps and all scored windows, FDE the error at step P; both
in pixels and normalised by the image diagonal. Overall figures pool every window of every
sequence (not a mean of per-sequence means).

``ADE_own_px`` and ``ADE_shared_px`` split off the error a whole swarm shares: in every window group with at
least two scored agents, the group's mean error vector at each step is the shared error (``ADE_shared_px`` is
the mean of its norm over those windows and steps), and ``ADE_own_px`` the mean norm of each agent's error less
it: the error in each UAV's motion relative to the others. The shared part is (mostly) the common motion nobody
forecast, the camera's or the whole swarm's change of course; on UAVSwarm it is the larger part of every
predictor's error. Windows of single-agent groups are left out of both (NaN when there are none).

Example:
    >>> import numpy as np
    >>> err = np.array([[1.0, 3.0], [2.0, 2.0]])  # (windows, P) pixel errors
    >>> s = ForecastStats.from_errors(err, err / 10)
    >>> round(s.ade_px, 2), round(s.fde_px, 2), s.windows
    (2.0, 2.5, 2)
"""

from __future__ import annotations

from collections.abc import Sequence as SequenceABC
from dataclasses import dataclass, field

import numpy as np

from sctmot.errors import SctmotError
from sctmot.io import Sequence
from sctmot.motion.base import MotionPredictor
from sctmot.motion.windows import WindowGroup, extract_windows, pad_groups


@dataclass
class ForecastStats:
    """Errors of one predictor on a set of windows."""

    ade_px: float
    fde_px: float
    ade_norm: float
    fde_norm: float
    windows: int
    per_step_px: list[float] = field(default_factory=list)
    ade_own_px: float = float("nan")
    ade_shared_px: float = float("nan")

    @classmethod
    def from_errors(
        cls,
        err_px: np.ndarray,
        err_norm: np.ndarray,
        err_own: np.ndarray | None = None,
        err_shared: np.ndarray | None = None,
    ) -> ForecastStats:
        """Build from ``(windows, P)`` error arrays (pixels and diagonal-normalised; ``err_own`` / ``err_shared``:
        the pixel error less the swarm-shared part / the norm of that part, NaN rows for windows without one)."""
        if len(err_px) == 0:
            nan = float("nan")
            return cls(nan, nan, nan, nan, 0, [])
        keep = lambda e: e[~np.isnan(e).any(1)] if e is not None else np.zeros((0, 1))  # noqa: E731
        own, shared = keep(err_own), keep(err_shared)
        return cls(
            ade_px=float(err_px.mean()),
            fde_px=float(err_px[:, -1].mean()),
            ade_norm=float(err_norm.mean()),
            fde_norm=float(err_norm[:, -1].mean()),
            windows=int(len(err_px)),
            per_step_px=[float(x) for x in err_px.mean(0)],
            ade_own_px=float(own.mean()) if len(own) else float("nan"),
            ade_shared_px=float(shared.mean()) if len(shared) else float("nan"),
        )

    def to_json(self) -> dict[str, float | int | list[float] | None]:
        """The JSON record; undefined figures (no windows, no multi-UAV window) are ``null``, not NaN."""
        num = lambda x: None if np.isnan(x) else x  # noqa: E731
        return {
            "ADE_px": num(self.ade_px),
            "FDE_px": num(self.fde_px),
            "ADE_norm": num(self.ade_norm),
            "FDE_norm": num(self.fde_norm),
            "windows": self.windows,
            "ADE_own_px": num(self.ade_own_px),
            "ADE_shared_px": num(self.ade_shared_px),
            "per_step_px": self.per_step_px,
        }


def predict_groups(predictor: MotionPredictor, groups: list[WindowGroup], batch: int = 256) -> list[np.ndarray]:
    """Run ``predictor`` on window groups (batched, padded); returns ``(N, P, 2)`` per group.

    A predictor with a fixed, shorter history than the windows gets their last ``history`` frames.
    """
    out: list[np.ndarray] = []
    for s in range(0, len(groups), batch):
        chunk = groups[s : s + batch]
        sizes = {g.image_size for g in chunk}
        if len(sizes) != 1:  # one image size per call; split the chunk
            for g in chunk:
                out.extend(predict_groups(predictor, [g], batch))
            continue
        arr = pad_groups(chunk)
        t = predictor.history if predictor.fixed_history else arr["positions"].shape[2]
        if t > arr["positions"].shape[2]:
            raise SctmotError(f"a predictor needs T={t} history frames; the windows have {arr['positions'].shape[2]}")
        pos, sz = arr["positions"][:, :, -t:], arr["sizes"][:, :, -t:]
        pred = predictor.predict(pos, arr["mask"], chunk[0].image_size, sizes=sz)
        out.extend(np.asarray(pred)[i, : len(g.ids)] for i, g in enumerate(chunk))
    return out


def window_errors(groups: list[WindowGroup], preds: list[np.ndarray]) -> tuple[np.ndarray, ...]:
    """``(windows, P)`` arrays over the scored windows: pixel and diagonal-normalised errors, the pixel error
    less the part the window's swarm shares, and the norm of that part (the last two NaN for the windows of
    groups with one scored agent)."""
    if not groups:
        return (np.zeros((0, 0)),) * 4
    errs, own, shared = [], [], []
    for g, p in zip(groups, preds, strict=True):
        res = p[g.target_mask] - g.target[g.target_mask]  # (n, P, 2)
        errs.append(np.linalg.norm(res, axis=-1))
        common = res.mean(0, keepdims=True) if len(res) > 1 else np.full_like(res[:1], np.nan)  # (1, P, 2)
        own.append(np.linalg.norm(res - common, axis=-1))
        shared.append(np.linalg.norm(common, axis=-1).repeat(len(res), 0))
    err = np.concatenate(errs, 0)
    return err, err / float(np.hypot(*groups[0].image_size)), np.concatenate(own, 0), np.concatenate(shared, 0)


@dataclass
class ForecastResult:
    """Per-predictor overall and per-sequence statistics."""

    overall: dict[str, ForecastStats]
    per_sequence: dict[str, dict[str, ForecastStats]]

    def to_json(self) -> dict:
        return {
            "predictors": {k: v.to_json() for k, v in self.overall.items()},
            "per_sequence": {s: {k: v.to_json() for k, v in d.items()} for s, d in self.per_sequence.items()},
        }


def evaluate_forecast(
    seqs: SequenceABC[Sequence],
    predictors: dict[str, MotionPredictor],
    history: int = 8,
    horizon: int = 12,
    progress: bool = False,
) -> ForecastResult:
    """ADE/FDE of each predictor on every window of ``seqs`` (see the module docstring).

    Args:
        seqs: sequences with ground truth.
        predictors: name -> predictor (each must accept ``history`` frames and return ``horizon``).
        history: T.
        horizon: P.
        progress: show a tqdm bar over sequences.

    Raises:
        SctmotError: no object of ``seqs`` is observed for ``history + horizon`` consecutive frames (there would
            be nothing to score), found before any predictor runs.
    """
    from tqdm import tqdm

    px: dict[str, list[np.ndarray]] = {k: [] for k in predictors}
    nm: dict[str, list[np.ndarray]] = {k: [] for k in predictors}
    own: dict[str, list[np.ndarray]] = {k: [] for k in predictors}
    shared: dict[str, list[np.ndarray]] = {k: [] for k in predictors}
    per_seq: dict[str, dict[str, ForecastStats]] = {}
    windows = {seq.name: extract_windows(seq.load_gt(), seq.info, history, horizon) for seq in seqs}
    if not any(windows.values()):
        raise SctmotError(
            f"no object in the {len(seqs)} sequence(s) is observed for T+P = {history}+{horizon} consecutive frames: "
            "nothing to score (lower --history or --horizon)"
        )
    for seq in tqdm(seqs, desc="forecast", disable=not progress):
        groups = windows[seq.name]
        per_seq[seq.name] = {}
        for name, pred in predictors.items():
            errors = window_errors(groups, predict_groups(pred, groups))  # px, norm, own, shared
            if len(errors[0]):
                for acc, e in zip((px, nm, own, shared), errors, strict=True):
                    acc[name].append(e)
            per_seq[seq.name][name] = ForecastStats.from_errors(*errors)
    pooled = lambda a, k: np.concatenate(a[k]) if a[k] else np.zeros((0, horizon))  # noqa: E731
    overall = {k: ForecastStats.from_errors(*(pooled(a, k) for a in (px, nm, own, shared))) for k in predictors}
    return ForecastResult(overall, per_seq)


def format_forecast(stats: dict[str, ForecastStats], title: str) -> str:
    """A fixed-width table of ADE/FDE per predictor, with the ADE split into own and swarm-shared error."""
    from sctmot.io.report import Column, format_table

    cols = [
        Column("name", "predictor", 14, "", "<"),
        Column("ade_px", "ADE px", 9, ".3f"),
        Column("fde_px", "FDE px", 9, ".3f"),
        Column("ade_norm", "ADE norm", 10, ".5f"),
        Column("fde_norm", "FDE norm", 10, ".5f"),
        Column("windows", width=9, fmt="d"),
        Column("ade_own_px", "own", 8, ".3f"),
        Column("ade_shared_px", "shared", 8, ".3f"),
    ]
    return title + "\n" + format_table([{"name": k, **vars(s)} for k, s in stats.items()], cols)
