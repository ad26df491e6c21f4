"""Association top-1 of appearance embeddings: how often a tracklet's own detection is the most similar one.

Ground-truth clips come from :class:`SequenceCrops` (every visible gt box of a sequence, cut once).

For every tracklet of a clip detected at frame t with an earlier frame, its parts are pooled over its frames
before t by the posture attention (:func:`~sctmot.models.appearance.posture_attention`), and each detection of
frame t is scored by the mean over parts of the cosine similarity to them (M_A before its mapping to [0, 1]); a
hit is the tracklet's own detection ranking first. Chance is ``1 / (detections in the frame)``.

Counts come by UAV size bin (``< 8``, ``8-16``, ``16-32``, ``>= 32`` px of ``sqrt(w h)`` of the tracklet's own box
at t) and by swarm kind (``mixed`` airframe types or ``homogeneous``) when known.

Example:
    >>> import torch
    >>> e = torch.nn.functional.normalize(torch.randn(1, 3, 2, 4), dim=-1).repeat(4, 1, 1, 1)  # (T, N, n, d)
    >>> out = association_top1(e, torch.ones(4, 3, dtype=torch.bool), np.full((4, 3), 10.0), AppearanceConfig())
    >>> out["all"], out["8-16px"]
    ((9, 9), (9, 9))
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Sequence as SequenceABC
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from sctmot.errors import SctmotError
from sctmot.io.frames import MotSequenceSource
from sctmot.io.mot import Sequence
from sctmot.models.appearance import AppearanceBranch, AppearanceConfig, crop_boxes, crops_tensor, posture_attention

#: Size bins (px of ``sqrt(w h)``): label, lower bound, upper bound.
SIZE_BINS: tuple[tuple[str, float, float], ...] = (
    ("<8px", 0.0, 8.0),
    ("8-16px", 8.0, 16.0),
    ("16-32px", 16.0, 32.0),
    (">=32px", 32.0, np.inf),
)


def swarm_kind(mixed: bool | None) -> str | None:
    """``"mixed"`` or ``"homogeneous"`` (airframe types), ``None`` when unknown."""
    return None if mixed is None else ("mixed" if mixed else "homogeneous")


def _keys(size: float, kind: str | None) -> list[str]:
    """The counters a trial of a UAV of ``size`` px in a swarm of ``kind`` adds to: all, its size bin, its kind."""
    return ["all", *(b for b, lo, hi in SIZE_BINS if lo <= size < hi), *([kind] if kind else [])]


def association_top1(
    parts: torch.Tensor,
    present: torch.Tensor,
    sizes: np.ndarray,
    config: AppearanceConfig,
    mixed: bool | None = None,
) -> dict[str, tuple[int, int]]:
    """``(hits, trials)`` of one clip, overall (``all``), per size bin and per swarm kind.

    Args:
        parts: ``(T, N, n, d)`` unit part vectors (N identities over T frames).
        present: ``(T, N)`` bool.
        sizes: ``(T, N)`` box sizes ``sqrt(w h)`` px (NaN where absent).
        config: the posture attention's temperature.
        mixed: whether the swarm mixes airframe types (``None``: no swarm-kind counts).
    """
    out: dict[str, list[int]] = {"all": [0, 0]}
    kind = swarm_kind(mixed)
    window = parts.transpose(0, 1)  # (N, T, n, d)
    for t in range(1, parts.shape[0]):
        seen = (present[:t].any(0) & present[t]).numpy()
        cand = present[t].numpy()
        if not seen.any():
            continue
        pooled = posture_attention(window[seen, :t], present[:t].T[seen], config.posture_temperature)  # (M, n, d)
        sim = torch.einsum("mpd,ipd->mi", pooled, parts[t, cand]) / parts.shape[2]  # (M, C)
        own = np.cumsum(cand)[seen] - 1  # each tracklet's own detection among the candidates
        hits = (sim.argmax(1).numpy() == own).astype(int)
        for h, size in zip(hits, sizes[t, seen], strict=True):
            for key in _keys(size, kind):
                c = out.setdefault(key, [0, 0])
                c[0] += int(h)
                c[1] += 1
    return {k: (h, n) for k, (h, n) in out.items()}


@dataclass
class SequenceCrops:
    """Every cropped gt box of one sequence: ``crops`` ``(M, c, c, 3)`` uint8 with ``frames``, ``ids`` and box
    ``sizes`` (``sqrt(w h)`` px) ``(M,)``, and whether the swarm mixes airframe types."""

    name: str
    crops: np.ndarray
    frames: np.ndarray
    ids: np.ndarray
    sizes: np.ndarray
    mixed: bool | None

    def clip(self, rng: np.random.Generator, length: int, max_ids: int) -> tuple[np.ndarray, np.ndarray]:
        """A random clip: ``index`` ``(T, N)`` into the crops (``-1`` where identity n is absent at frame t) and the
        clip's identities ``(N,)``."""
        lo, hi = int(self.frames.min()), int(self.frames.max())
        start = int(rng.integers(lo, max(hi - length + 1, lo) + 1))
        sel = np.flatnonzero((self.frames >= start) & (self.frames < start + length))
        ids = np.unique(self.ids[sel])
        if len(ids) > max_ids:
            ids = np.sort(rng.choice(ids, max_ids, replace=False))
        index = np.full((length, len(ids)), -1, np.int64)
        slot = np.searchsorted(ids, self.ids[sel])
        ok = (slot < len(ids)) & (ids[np.minimum(slot, len(ids) - 1)] == self.ids[sel])
        index[self.frames[sel][ok] - start, slot[ok]] = sel[ok]
        return index, ids


#: Why a sequence gives no crop (an empty gt.txt: a clip with no UAV in view, or every box below the visibility).
NO_CROP = "no visible ground-truth box with an image to crop"


def crop_sequence(
    seq: Sequence, config: AppearanceConfig, jitter: float, min_visibility: float, rng: np.random.Generator
) -> SequenceCrops:
    """Cut the crops of every visible gt box of ``seq`` (boxes jittered by ``jitter`` of their size); an error
    when there is none."""
    bank = _crop_sequence(seq, config, jitter, min_visibility, rng)
    if bank is None:
        raise SctmotError(f"{seq.path}: {NO_CROP}")
    return bank


def _crop_sequence(
    seq: Sequence, config: AppearanceConfig, jitter: float, min_visibility: float, rng: np.random.Generator
) -> SequenceCrops | None:
    """:func:`crop_sequence`, ``None`` when there is no crop."""
    gt = seq.load_gt()
    keep = gt.vis < 0  # no visibility column: keep all
    keep |= gt.vis >= min_visibility
    gt = gt.select(keep)
    by_frame, xyxy = gt._frame_index(), gt.xyxy
    crops, frames, ids, sizes = [], [], [], []
    for f, image in MotSequenceSource(seq.path):
        idx = by_frame.get(f)
        if idx is None or len(idx) == 0:
            continue
        boxes = xyxy[idx]
        wh = boxes[:, 2:] - boxes[:, :2]
        ctr = (boxes[:, :2] + boxes[:, 2:]) / 2 + rng.normal(0, jitter, (len(idx), 2)) * wh
        wh = wh * np.exp(rng.normal(0, jitter, (len(idx), 2)))
        crops.append(crop_boxes(image, np.concatenate([ctr - wh / 2, ctr + wh / 2], 1), config))
        frames.append(np.full(len(idx), f))
        ids.append(gt.ids[idx])
        sizes.append(np.sqrt(np.prod(boxes[:, 2:] - boxes[:, :2], 1)))
    if not crops:
        return None
    return SequenceCrops(
        seq.name,
        np.concatenate(crops),
        np.concatenate(frames).astype(np.int64),
        np.concatenate(ids).astype(np.int64),
        np.concatenate(sizes),
        mixed_airframes(seq),
    )


def mixed_airframes(seq: Sequence) -> bool | None:
    """Whether a SynthSwarm sequence mixes airframe types (``synthswarm.json``); ``None`` when unknown."""
    meta = Path(seq.path) / "synthswarm.json"
    if not meta.is_file():
        return None
    types = json.loads(meta.read_text()).get("types", {})
    return len(set(types.values())) > 1


def clip_parts(
    model: AppearanceBranch, bank: SequenceCrops, index: np.ndarray, photometric: float, rng: np.random.Generator
) -> tuple[torch.Tensor, torch.Tensor]:
    """Part vectors ``(T, N, n, d)`` of a clip (zeros where absent) and its ``present`` mask ``(T, N)``."""
    present = index >= 0
    x = crops_tensor(bank.crops[index[present]])  # (M, 3, c, c)
    if photometric > 0:
        x = (x * (1 + rng.uniform(-photometric, photometric)) + rng.uniform(-photometric, photometric) / 2).clamp(0, 1)
    emb = model(x)  # (M, n, d)
    parts = emb.new_zeros(index.shape + emb.shape[1:])
    parts[torch.as_tensor(present)] = emb
    return parts, torch.as_tensor(present)


def validation_clips(banks: list[SequenceCrops], n: int, length: int, max_ids: int, seed: int) -> list[tuple]:
    """A fixed draw of ``n`` clips ``(bank index, index, ids)`` over ``banks`` (weighted by their crops); a
    warning when ``length`` exceeds every sequence's span of cropped frames (each clip then holds only what its
    sequence has, and the window asked for is never seen)."""
    span = max(int(b.frames.max() - b.frames.min()) + 1 for b in banks)
    if length > span:
        warnings.warn(
            f"clips of {length} frames are longer than every sequence (the longest spans {span} frames with crops): "
            "each clip holds only what its sequence has",
            stacklevel=2,
        )
    rng = np.random.default_rng(seed + 1_000_003)
    p = np.array([len(b.crops) for b in banks], np.float64)
    out = []
    for _ in range(n):
        b = int(rng.choice(len(banks), p=p / p.sum()))
        out.append((b, *banks[b].clip(rng, length, max_ids)))
    return out


@torch.no_grad()
def evaluate_top1(
    model: AppearanceBranch, banks: list[SequenceCrops], clips: list[tuple], config: AppearanceConfig
) -> dict[str, Any]:
    """Association top-1 of ``model`` over ``clips`` (see :func:`~sctmot.eval.association.association_top1`)."""
    model.eval()
    rng = np.random.default_rng(0)
    totals: dict[str, list[int]] = {}
    for b, index, _ in clips:
        parts, present = clip_parts(model, banks[b], index, 0.0, rng)
        sizes = np.where(index >= 0, banks[b].sizes[np.maximum(index, 0)], np.nan)
        for key, (hit, n) in association_top1(parts, present, sizes, config, banks[b].mixed).items():
            t = totals.setdefault(key, [0, 0])
            t[0] += hit
            t[1] += n
    return {k: {"top1": h / max(n, 1), "n": n} for k, (h, n) in sorted(totals.items())}


def crop_sequences(
    seqs: SequenceABC[Sequence],
    config: AppearanceConfig,
    jitter: float,
    min_visibility: float,
    rng: np.random.Generator,
    progress: bool = True,
    desc: str = "crop",
) -> list[SequenceCrops]:
    """:func:`crop_sequence` of every sequence, with a progress bar; one without a crop (an empty gt) is skipped
    with a warning, and is an error only when no sequence has one."""
    from tqdm import tqdm

    if not seqs:
        raise SctmotError("no sequence to crop (need sequences with img1/ and gt/gt.txt)")
    bar = tqdm(seqs, desc, disable=not progress)
    banks = [(s, _crop_sequence(s, config, jitter, min_visibility, rng)) for s in bar]
    empty = [s for s, b in banks if b is None]
    if len(empty) == len(banks):
        others = f" (nor in the {len(empty) - 1} other sequences)" if len(empty) > 1 else ""
        raise SctmotError(f"{empty[0].path}: {NO_CROP}{others}")
    for seq in empty:
        warnings.warn(f"{seq.name}: {NO_CROP}, skipped", stacklevel=2)
    return [b for _, b in banks if b is not None]


#: Columns of :func:`format_top1` (keys of :func:`association_top1`).
TOP1_KEYS: tuple[str, ...] = ("all", *(b for b, _, _ in SIZE_BINS), "homogeneous", "mixed")


def chance_top1(banks: list[SequenceCrops], clips: list[tuple]) -> dict[str, dict[str, float]]:
    """The top-1 of a random ranking on ``clips``: the mean of ``1 / detections in the frame`` per trial."""
    totals: dict[str, list[float]] = {}
    for b, index, _ in clips:
        present = index >= 0
        sizes = np.where(present, banks[b].sizes[np.maximum(index, 0)], np.nan)
        kind = swarm_kind(banks[b].mixed)
        for t in range(1, len(index)):
            seen = present[:t].any(0) & present[t]
            for size in sizes[t, seen]:
                for key in _keys(size, kind):
                    c = totals.setdefault(key, [0.0, 0])
                    c[0] += 1.0 / present[t].sum()
                    c[1] += 1
    return {k: {"top1": h / max(n, 1), "n": int(n)} for k, (h, n) in sorted(totals.items())}


def evaluate_appearance(
    models: dict[str, AppearanceBranch],
    seqs: SequenceABC[Sequence],
    clips: int = 200,
    length: int = 16,
    max_ids: int = 16,
    jitter: float = 0.08,
    seed: int = 0,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Association top-1 of every model of ``models`` (label -> branch) on one fixed draw of ``clips`` gt clips of
    ``seqs`` (crops cut with the first model's crop settings), and the ``chance`` row; one row per label with
    ``top1`` and ``n`` per :data:`TOP1_KEYS` entry."""
    first = next(iter(models.values()))
    banks = crop_sequences(seqs, first.config, jitter, 0.3, np.random.default_rng(seed), progress, "crop")
    draw = validation_clips(banks, clips, length, max_ids, seed)
    rows = [{"model": label, **evaluate_top1(m, banks, draw, m.config)} for label, m in models.items()]
    return [*rows, {"model": "chance", **chance_top1(banks, draw)}]


def format_top1(rows: list[dict[str, Any]], markdown: bool = False) -> str:
    """The rows of :func:`evaluate_appearance` as a table of top-1 in % (with the trial count of the first)."""
    from sctmot.io.report import Column, format_table

    keys = [k for k in TOP1_KEYS if any(k in r for r in rows)]
    cols = [Column("model", "model", 28, "", "<"), *(Column(k, k, 12, ".2f") for k in keys)]
    flat = [{"model": r["model"], **{k: 100 * r[k]["top1"] for k in keys if k in r}} for r in rows]
    counts = {"model": "trials", **{k: rows[0][k]["n"] for k in keys if k in rows[0]}}
    cols_n = [Column("model", "model", 28, "", "<"), *(Column(k, k, 12, "d") for k in keys)]
    return format_table(flat, cols, markdown) + "\n" + format_table([counts], cols_n, markdown).split("\n", 2)[-1]
