"""Perturbed-ground-truth detections: the seeded "public detections" of every back-end comparison.

Following DESIGN §4, each considered gt box (``conf != 0``) of a sequence is turned into a
detection with

* centre jitter proportional to the box size (``dx ~ N(0, center_jitter·w)``, same for y with h),
* log-normal size jitter (``w' = w·exp(N(0, size_jitter))``, independently for h),
* random misses (``miss_rate``), burst misses (a burst starts on a track's observed frame with
  probability ``burst_start`` and hides the next ``L ~ U{burst_len}`` of its observations), and extra
  misses for tiny boxes (``sqrt(w·h) < tiny_px``: extra ``tiny_miss_rate``),
* scores: a share ``low_score_share`` of the true detections gets ``U(low_score_range)`` (below the
  tracker's high threshold ~0.5), the rest ``U(high_score_range)``;

plus false positives: near targets (per gt box with probability ``fp_near_rate``, a box of similar
size at ``U(fp_near_dist)``·max(w, h) from its centre) and away from targets (``Poisson(fp_far_per_frame)``
per frame, uniform over the image, sized like a random gt box of the sequence), scored ``U(fp_score_range)``.

Presets (:data:`PERTURB_PRESETS`): ``easy``, ``medium`` and ``hard``, written in
``sctmot/configs/perturb-<name>.yaml``; ``medium`` is the :class:`PerturbConfig` defaults, and a YAML file of
fields overrides those (``sctmot perturb --preset my.yaml``).

Randomness is a NumPy ``Generator`` seeded from ``(seed, sequence name)``, so one seed gives the
same detections for a sequence whatever other sequences are processed with it.

Example:
    >>> from sctmot.io import MotTable, SeqInfo
    >>> gt = MotTable.from_arrays(frame=[1, 2, 3], ids=[1, 1, 1], boxes=[[10, 10, 20, 20]] * 3)
    >>> det = perturb_detections(gt, SeqInfo("S", 3, 100, 80), "easy", seed=0)
    >>> again = perturb_detections(gt, SeqInfo("S", 3, 100, 80), "easy", seed=0)
    >>> bool((det.ids == -1).all()), bool(np.array_equal(det.boxes, again.boxes))
    (True, True)
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np

from sctmot.config import check_ranges, load_config
from sctmot.errors import SctmotError
from sctmot.io.mot import MotTable, SeqInfo, Sequence, write_det

__all__ = [
    "PERTURB_PRESETS",
    "PerturbConfig",
    "expected_stats",
    "perturb_detections",
    "perturb_sequences",
    "perturb_with_sources",
    "resolve_perturb_config",
]


@dataclass(frozen=True)
class PerturbConfig:
    """Parameters of :func:`perturb_detections` (defaults = the ``medium`` preset; see the module table).

    Example:
        >>> PerturbConfig().miss_rate, PERTURB_PRESETS["hard"].miss_rate
        (0.05, 0.1)
    """

    center_jitter: float = 0.06
    size_jitter: float = 0.06
    miss_rate: float = 0.05
    burst_start: float = 0.005
    burst_len: tuple[int, int] = (3, 10)
    tiny_px: float = 16.0
    tiny_miss_rate: float = 0.08
    low_score_share: float = 0.15
    low_score_range: tuple[float, float] = (0.1, 0.45)
    high_score_range: tuple[float, float] = (0.6, 1.0)
    fp_near_rate: float = 0.02
    fp_near_dist: tuple[float, float] = (1.5, 4.0)
    fp_far_per_frame: float = 0.2
    fp_score_range: tuple[float, float] = (0.1, 0.7)

    #: Intervals of the fields (:func:`sctmot.config.check_ranges`); the ranges are (low, high) pairs too.
    RANGES: ClassVar[dict[str, str]] = {
        "center_jitter": "[0, inf)",
        "size_jitter": "[0, inf)",
        "miss_rate": "[0, 1]",
        "burst_start": "[0, 1]",
        "burst_len": "[1, 100000]",
        "tiny_px": "[0, inf)",
        "tiny_miss_rate": "[0, 1]",
        "low_score_share": "[0, 1]",
        "low_score_range": "[0, 1]",
        "high_score_range": "[0, 1]",
        "fp_near_rate": "[0, 1]",
        "fp_near_dist": "[0, inf)",
        "fp_far_per_frame": "[0, 1000]",
        "fp_score_range": "[0, 1]",
    }

    def __post_init__(self) -> None:
        for name in ("burst_len", "low_score_range", "high_score_range", "fp_near_dist", "fp_score_range"):
            pair = getattr(self, name)
            if len(pair) != 2 or not pair[0] <= pair[1]:
                raise SctmotError(f"perturb config: {name} = {list(pair)} must be [low, high] with low <= high")
        check_ranges(self, "perturb config", self.RANGES)


#: The named presets, read from ``configs/perturb-{easy,medium,hard}.yaml``.
PERTURB_PRESETS: dict[str, PerturbConfig] = {
    n: load_config(PerturbConfig, f"perturb-{n}") for n in ("easy", "medium", "hard")
}


def resolve_perturb_config(preset: str | Path | PerturbConfig) -> PerturbConfig:
    """A :class:`PerturbConfig` from a preset name, a YAML file of overrides (of ``medium``), or itself."""
    if isinstance(preset, PerturbConfig):
        return preset
    if str(preset) in PERTURB_PRESETS:
        return PERTURB_PRESETS[str(preset)]
    if Path(preset).suffix in (".yaml", ".yml"):
        return load_config(PerturbConfig, preset)
    raise SctmotError(f"unknown perturb preset {str(preset)!r}; known: {', '.join(PERTURB_PRESETS)} or a .yaml file")


def _rng(seed: int, name: str) -> np.random.Generator:
    if seed < 0:
        raise SctmotError(f"seed must be >= 0, got {seed}")
    name_key = int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "little")
    return np.random.default_rng(np.random.SeedSequence([seed, name_key]))


def _burst_mask(gt: MotTable, cfg: PerturbConfig, rng: np.random.Generator) -> np.ndarray:
    """``(K,)`` bool: rows hidden by a burst over each track's consecutive observations."""
    hidden = np.zeros(len(gt), bool)
    order = np.lexsort((gt.frame, gt.ids))  # rows grouped by track, in time order
    ids = gt.ids[order]
    starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
    ends = np.r_[starts[1:], len(order)]
    for s, e in zip(starts, ends, strict=True):
        n = e - s
        begin = np.flatnonzero(rng.random(n) < cfg.burst_start)
        lengths = rng.integers(cfg.burst_len[0], cfg.burst_len[1] + 1, size=len(begin))
        cover = np.zeros(n + 1, np.int64)  # difference array over the track's rows
        np.add.at(cover, begin, 1)
        np.add.at(cover, np.minimum(begin + lengths, n), -1)
        hidden[order[s:e]] = np.cumsum(cover[:n]) > 0
    return hidden


def expected_stats(gt: MotTable, info: SeqInfo, preset: str | Path | PerturbConfig) -> dict[str, float]:
    """The exact expectations of what :func:`perturb_with_sources` produces for one sequence.

    A considered box at position ``i`` of its track survives the random miss, the tiny miss (when
    tiny) and every burst started on the ``i`` previous observations:
    ``P(no burst) = prod_{d=0..min(i, Lmax-1)} (1 - burst_start·P(L > d))``.

    Returns:
        ``{"miss_rate": share of considered gt boxes missed, "false_positives": expected FP count,
        "low_score_share": share of true detections with a score below 0.5}``.

    Example:
        >>> from sctmot.io import MotTable, SeqInfo
        >>> gt = MotTable.from_arrays(frame=[1, 2], ids=[1, 1], boxes=[[0, 0, 40, 40]] * 2)
        >>> round(expected_stats(gt, SeqInfo("S", 2, 64, 64), PerturbConfig(burst_start=0))["miss_rate"], 6)
        0.05
    """
    cfg = resolve_perturb_config(preset)
    g = gt.select(gt.score != 0)
    lo, hi = cfg.burst_len
    d = np.arange(hi)
    p_longer = np.clip((hi - np.maximum(d, lo - 1)) / (hi - lo + 1), 0.0, 1.0)  # P(L > d), (Lmax,)
    survive = np.cumprod(1 - cfg.burst_start * p_longer)
    order = np.lexsort((g.frame, g.ids))
    ids = g.ids[order]
    first = np.maximum.accumulate(np.where(np.r_[True, ids[1:] != ids[:-1]], np.arange(len(ids)), 0))
    position = np.empty(len(g), np.int64)
    position[order] = np.arange(len(ids)) - first  # index of each row within its track
    tiny = np.sqrt(g.boxes[:, 2] * g.boxes[:, 3]) < cfg.tiny_px
    keep = (1 - cfg.miss_rate) * (1 - tiny * cfg.tiny_miss_rate) * survive[np.minimum(position, hi - 1)]
    low_share = cfg.low_score_share if cfg.low_score_range[1] < 0.5 <= cfg.high_score_range[0] else float("nan")
    return {
        "miss_rate": float(1 - keep.mean()) if len(g) else 0.0,
        "false_positives": cfg.fp_near_rate * len(g) + cfg.fp_far_per_frame * info.seq_length,
        "low_score_share": low_share,
    }


def _uniform(rng: np.random.Generator, bounds: tuple[float, float], n: int) -> np.ndarray:
    return rng.uniform(bounds[0], bounds[1], size=n)


def perturb_with_sources(
    gt: MotTable, info: SeqInfo, preset: str | Path | PerturbConfig = "medium", seed: int = 0
) -> tuple[MotTable, np.ndarray]:
    """:func:`perturb_detections` plus, per detection row, the gt row index it came from (``-1``: FP).

    Returns:
        ``(det, source)``: the detections sorted by frame and a ``(K,)`` int64 array of indices into ``gt``.
    """
    cfg = resolve_perturb_config(preset)
    rng = _rng(seed, info.name)
    considered = np.flatnonzero(gt.score != 0)
    g = gt.select(considered)
    k = len(g)
    w, h = g.boxes[:, 2], g.boxes[:, 3]

    # misses: random, tiny, bursts                                                   (K,) bool each
    tiny = np.sqrt(w * h) < cfg.tiny_px
    missed = (rng.random(k) < cfg.miss_rate) | (tiny & (rng.random(k) < cfg.tiny_miss_rate)) | _burst_mask(g, cfg, rng)
    keep = np.flatnonzero(~missed)

    # true detections: centre and size jitter relative to the box size, scores
    c = g.centers[keep] + rng.normal(0.0, cfg.center_jitter, (len(keep), 2)) * g.boxes[keep, 2:]  # (Kt, 2)
    wh = g.boxes[keep, 2:] * np.exp(rng.normal(0.0, cfg.size_jitter, (len(keep), 2)))  # (Kt, 2)
    low = rng.random(len(keep)) < cfg.low_score_share
    score = np.where(low, _uniform(rng, cfg.low_score_range, len(keep)), _uniform(rng, cfg.high_score_range, len(keep)))

    # false positives near targets: similar size, 1.5-4 box sizes away in a random direction
    near = np.flatnonzero(rng.random(k) < cfg.fp_near_rate)
    angle = rng.uniform(0.0, 2 * math.pi, len(near))
    dist = _uniform(rng, cfg.fp_near_dist, len(near)) * g.boxes[near, 2:].max(axis=1)
    near_c = g.centers[near] + dist[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1)  # (Kn, 2)
    near_wh = g.boxes[near, 2:] * rng.uniform(0.7, 1.3, (len(near), 2))

    # false positives away from targets: Poisson per frame, uniform over the image, gt-like sizes
    n_far = rng.poisson(cfg.fp_far_per_frame, info.seq_length)  # (seq_length,)
    far_frame = np.repeat(np.arange(1, info.seq_length + 1), n_far)
    m = len(far_frame)
    if k:
        far_wh = g.boxes[rng.integers(0, k, m), 2:] * np.exp(rng.normal(0.0, 0.2, (m, 2)))
    else:
        far_wh = np.full((m, 2), 0.02 * info.diagonal)
    size = np.array([info.im_width, info.im_height], np.float64)
    far_c = far_wh / 2 + rng.random((m, 2)) * np.maximum(size - far_wh, 0.0)

    frame = np.concatenate([g.frame[keep], g.frame[near], far_frame])
    centers = np.concatenate([c, near_c, far_c])
    sizes = np.maximum(np.concatenate([wh, near_wh, far_wh]), 1.0)  # >= 1 px, so det files stay valid
    scores = np.concatenate([score, _uniform(rng, cfg.fp_score_range, len(near) + m)])
    source = np.concatenate([considered[keep], np.full(len(near) + m, -1, np.int64)])
    boxes = np.concatenate([centers - sizes / 2, sizes], axis=1)  # (K', 4) xywh
    minus = np.full(len(frame), -1)
    det = MotTable.from_arrays(frame, minus, boxes, scores, klass=minus, vis=minus)
    order = np.argsort(det.frame, kind="stable")
    return det.select(order), source[order]


def perturb_detections(gt: MotTable, info: SeqInfo, preset: str | Path | PerturbConfig, seed: int) -> MotTable:
    """Seeded perturbed-ground-truth detections of one sequence (det rows, ids ``-1``).

    Args:
        gt: the sequence's ground truth; rows with ``conf == 0`` are ignored.
        info: its ``seqinfo.ini`` (image size for false positives, length, name for the seed).
        preset: ``easy``, ``medium``, ``hard``, a YAML file of overrides, or a :class:`PerturbConfig`.
        seed: non-negative; with the sequence name it seeds a NumPy ``Generator``.

    Returns:
        Detections sorted by frame, ready for :func:`~sctmot.io.mot.write_det`.

    Example:
        >>> from sctmot.io import MotTable, SeqInfo
        >>> gt = MotTable.from_arrays(frame=[1], ids=[7], boxes=[[10, 10, 20, 20]])
        >>> cfg = PerturbConfig(miss_rate=0, burst_start=0, fp_near_rate=0, fp_far_per_frame=0)
        >>> len(perturb_detections(gt, SeqInfo("S", 1, 100, 80), cfg, seed=3))
        1
    """
    return perturb_with_sources(gt, info, preset, seed)[0]


def perturb_sequences(
    seqs: list[Sequence], out_dir: str | Path, preset: str | Path | PerturbConfig, seed: int, progress: bool = True
) -> dict[str, float | int]:
    """Write ``out_dir/<SEQ>.txt`` perturbed detections for every sequence (``sctmot perturb``).

    Every gt file is read and validated before anything is written.

    Returns:
        Counts over all sequences: ``sequences``, ``gt_boxes`` (considered, ``conf != 0``), ``detections``,
        ``false_positives``, ``miss_rate`` (share of gt boxes without a detection) and ``low_share`` (share of
        true detections scored below 0.5).
    """
    from tqdm import tqdm

    cfg = resolve_perturb_config(preset)
    gts = [seq.load_gt() for seq in seqs]
    n_gt = n_true = n_fp = n_low = 0
    for seq, gt in tqdm(list(zip(seqs, gts, strict=True)), desc="perturb", unit="seq", disable=not progress):
        det, source = perturb_with_sources(gt, seq.info, cfg, seed)
        write_det(det, Path(out_dir) / f"{seq.name}.txt")
        n_gt += int((gt.score != 0).sum())
        n_true += int((source >= 0).sum())
        n_fp += int((source < 0).sum())
        n_low += int((det.score[source >= 0] < 0.5).sum())
    return {
        "sequences": len(seqs),
        "gt_boxes": n_gt,
        "detections": n_true + n_fp,
        "false_positives": n_fp,
        "miss_rate": 1 - n_true / n_gt if n_gt else 0.0,
        "low_share": n_low / n_true if n_true else 0.0,
    }
