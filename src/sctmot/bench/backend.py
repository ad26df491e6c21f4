"""Back-end benchmark: every tracker on the same detections, in one process, scored with TrackEval.

A tracker is named by a spec string:

- ``sctmot`` (SCT-MOT with its configured predictor, SMTP by default), ``sctmot+kalman``,
  ``sctmot+cv``, ``sctmot+eqmotion``, ... (``+NAME`` swaps the motion predictor: the ablation rows);
- a baseline of :mod:`sctmot.tracking.baselines` (``bytetrack``, ``ocsort``, ``hybridsort``,
  ``botsort``, ``deepocsort``, ``rf-sort``, ``rf-bytetrack``, ``rf-ocsort``) with its own defaults.

Back-end time is the time spent inside ``update`` calls only (detections are parsed before the
clock starts), per frame, and reported as a ratio to ByteTrack measured in the same run.

With training ground truth (``tune_on``), each tracker's main thresholds are also tuned by a small
grid search (:data:`TUNING_GRIDS`) maximising the mean HOTA over several perturbation presets of
that training gt, and a "tuned" row is added per tracker.

Example:
    >>> parse_trackers("sctmot+kalman,bytetrack")[0]
    TrackerSpec(label='sctmot+kalman', name='sctmot', predictor='kalman', params={})
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from sctmot.config import with_overrides
from sctmot.errors import SctmotError
from sctmot.eval import METRIC_KEYS, evaluate_tables, perturb_detections
from sctmot.io.mot import MotTable, SeqInfo, discover_sequences, read_det
from sctmot.io.splits import select_split
from sctmot.motion import MotionPredictor
from sctmot.tracking import SCTTracker, TrackerConfig, build_track_predictor
from sctmot.tracking.sequence import frame_arrays, track_frames

#: Small grids of each tracker's main thresholds for ``--tune-on`` (the product is searched).
TUNING_GRIDS: dict[str, dict[str, list[Any]]] = {
    "sctmot": {"high_thresh": [0.4, 0.55], "spatial.sigma": [0.45, 0.8], "report_lost": [2, 4]},
    "bytetrack": {"track_thresh": [0.45, 0.6], "match_thresh": [0.8, 0.95], "track_buffer": [25, 50]},
    "ocsort": {"det_thresh": [0.3, 0.5], "iou_threshold": [0.1, 0.3], "asso_func": ["iou", "giou"]},
    "hybridsort": {"det_thresh": [0.3, 0.5], "iou_threshold": [0.1, 0.3], "asso_func": ["iou", "giou"]},
    "botsort": {"track_high_thresh": [0.5, 0.6], "new_track_thresh": [0.6, 0.7], "match_thresh": [0.8, 0.95]},
    "deepocsort": {"det_thresh": [0.3, 0.5], "iou_threshold": [0.1, 0.3], "asso_func": ["iou", "giou"]},
    "rf-sort": {"track_activation_threshold": [0.5, 0.7], "minimum_iou_threshold": [0.05, 0.2]},
    "rf-bytetrack": {"track_activation_threshold": [0.5, 0.7], "minimum_iou_threshold": [0.05, 0.2]},
    "rf-ocsort": {"high_conf_det_threshold": [0.5, 0.7], "minimum_iou_threshold": [0.1, 0.3]},
}

#: The reference tracker for the time ratio.
REFERENCE = "bytetrack"

NOTES_TUNED = (
    "Tuned rows: the grid of sctmot.bench.backend.TUNING_GRIDS searched for the best mean HOTA over perturb "
    "presets (seed 0) of uavswarm-train sequences (never the scored ones):"
)


@dataclass
class TrackerSpec:
    """One benchmark row: a tracker name, an optional predictor swap and parameter overrides.

    ``params`` are :class:`~sctmot.tracking.TrackerConfig` fields (dotted for nested ones, e.g.
    ``spatial.sigma``) for sctmot, constructor keywords for baselines.
    """

    label: str
    name: str
    predictor: str | None = None
    params: dict[str, Any] = field(default_factory=dict)


def parse_trackers(text: str) -> list[TrackerSpec]:
    """Specs from a comma-separated list such as ``sctmot,sctmot+kalman,bytetrack``."""
    from sctmot.tracking.baselines import baseline_names

    specs = []
    for item in (t.strip() for t in text.split(",")):
        if not item:
            continue
        name, _, predictor = item.partition("+")
        if name != "sctmot" and (predictor or name not in baseline_names()):
            known = ", ".join(["sctmot", "sctmot+PREDICTOR", *baseline_names()])
            raise SctmotError(f"unknown tracker {item!r}; known: {known}")
        specs.append(TrackerSpec(item, name, predictor or None))
    if not specs:
        raise SctmotError("--trackers is empty")
    return specs


class TrackerFactory:
    """Builds a fresh tracker per sequence for a spec, loading each motion predictor once.

    Args:
        base_config: sctmot settings the specs' overrides apply to.
        weights: weights file per learned predictor name (others use their bundled weights), e.g.
            ``{"smtp": "runs/smtp.safetensors"}``; applies to ``sctmot+NAME`` rows too.
    """

    def __init__(self, base_config: TrackerConfig | None = None, weights: dict[str, str] | None = None) -> None:
        self.base_config = base_config or TrackerConfig()
        self.weights = dict(weights or {})
        self._predictors: dict[tuple[str, str | None], MotionPredictor] = {}

    def predictor(self, name: str, weights: str | None) -> MotionPredictor:
        key = (name, weights)
        if key not in self._predictors:
            p = build_track_predictor(name, weights)
            # one untimed call, so one-off library start-up (torch thread pool, oneDNN kernels) is not
            # charged to the first row's per-frame time
            pos = np.linspace(100.0, 200.0, 2 * p.history * 2).reshape(1, 2, p.history, 2)
            p.predict(pos, np.ones((1, 2), bool), (640, 384), sizes=np.full_like(pos, 10.0))
            self._predictors[key] = p
        return self._predictors[key]

    def __call__(self, spec: TrackerSpec, info: SeqInfo) -> Any:
        size = (info.im_width, info.im_height)
        if spec.name == "sctmot":
            cfg = with_overrides(self.base_config, spec.params, "tracker params")
            if spec.predictor is not None:
                cfg = replace(cfg, predictor=spec.predictor, weights=None)
            cfg = replace(cfg, weights=self.weights.get(cfg.predictor, cfg.weights))
            return SCTTracker(cfg, size, predictor=self.predictor(cfg.predictor, cfg.weights))
        from sctmot.tracking.baselines import build_baseline

        return build_baseline(spec.name, size, **spec.params)


@dataclass
class RunResult:
    """Results of one tracker over a set of sequences."""

    results: dict[str, MotTable]
    seconds: float
    frames: int

    @property
    def ms_per_frame(self) -> float:
        return 1000.0 * self.seconds / max(self.frames, 1)


def run_tracker(make: Callable[[SeqInfo], Any], frames: dict[str, tuple[list[np.ndarray], SeqInfo]]) -> RunResult:
    """Run a fresh tracker per sequence; time only the ``update`` calls.

    Args:
        make: builds the tracker for a sequence.
        frames: ``{sequence: (per-frame detection arrays, seqinfo)}`` from :func:`frame_arrays`.
    """
    results, seconds, n = {}, 0.0, 0
    for seq, (per_frame, info) in frames.items():
        results[seq], sec = track_frames(make(info), per_frame)
        seconds += sec
        n += len(per_frame)
    return RunResult(results, seconds, n)


def load_bench_inputs(
    gt_root: Path, det_dir: Path | None, split: str, limit: int | None = None
) -> tuple[dict[str, tuple[MotTable, SeqInfo]], dict[str, tuple[list[np.ndarray], SeqInfo]]]:
    """Gt tables and (when ``det_dir`` is given) per-frame detections of a split, validated up front.

    Args:
        gt_root: dataset root with ``SEQ/gt/gt.txt``.
        det_dir: folder of ``<SEQ>.txt`` detection files, or ``None``.
        split: a named split (:func:`~sctmot.io.splits.select_split`).
        limit: keep this many sequences, evenly spread over the sorted names.
    """
    seqs = select_split(discover_sequences(gt_root), split)
    if limit is not None and limit < len(seqs):
        seqs = [seqs[i] for i in np.linspace(0, len(seqs) - 1, max(limit, 1)).round().astype(int)]
    gts = {s.name: (s.load_gt(), s.info) for s in seqs}
    frames = {}
    if det_dir is not None:
        for s in seqs:
            path = Path(det_dir) / f"{s.name}.txt"
            if not path.is_file():
                raise SctmotError(f"{path}: no detection file for sequence {s.name}")
            frames[s.name] = (frame_arrays(read_det(path, s.info), s.info.seq_length), s.info)
    return gts, frames


def grid(name: str) -> list[dict[str, Any]]:
    """Every parameter combination of :data:`TUNING_GRIDS` ``[name]``."""
    g = TUNING_GRIDS.get(name, {})
    keys = list(g)
    return [dict(zip(keys, vals, strict=True)) for vals in itertools.product(*(g[k] for k in keys))]


def perturbed_frames(
    gts: dict[str, tuple[MotTable, SeqInfo]], preset: str, seed: int
) -> dict[str, tuple[list[np.ndarray], SeqInfo]]:
    """Seeded perturbed-gt detections of every sequence, as :func:`run_tracker` input."""
    return {
        s: (frame_arrays(perturb_detections(gt, info, preset, seed), info.seq_length), info)
        for s, (gt, info) in gts.items()
    }


def tune(
    spec: TrackerSpec,
    factory: TrackerFactory,
    gts: dict[str, tuple[MotTable, SeqInfo]],
    presets: Iterable[str],
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
) -> tuple[dict[str, Any], list[tuple[dict[str, Any], float]]]:
    """Grid-search ``spec``'s main thresholds for the best mean HOTA over ``presets`` of ``gts``.

    Returns:
        The best parameters and every ``(params, mean HOTA)`` tried.
    """
    per_preset = {p: perturbed_frames(gts, p, seed) for p in presets}
    tried = []
    for params in grid(spec.name):
        trial = replace(spec, params={**spec.params, **params})
        runs = [run_tracker(lambda info, t=trial: factory(t, info), frames) for frames in per_preset.values()]
        hota = [evaluate_tables(gts, r.results)["combined"]["HOTA"] for r in runs]
        tried.append((params, float(np.mean(hota))))
        if progress is not None:
            progress(f"{spec.label} {params}: mean HOTA {np.mean(hota):.2f}")
    best = max(tried, key=lambda t: t[1])[0] if tried else {}
    return best, tried


def score_row(spec: TrackerSpec, run: RunResult, gts: dict[str, tuple[MotTable, SeqInfo]]) -> dict[str, Any]:
    """One table row: TrackEval's combined scores plus the back-end time per frame."""
    scores = evaluate_tables(gts, run.results)["combined"]
    return {"tracker": spec.label, "params": spec.params, **{k: scores[k] for k in METRIC_KEYS},
            "ms_per_frame": run.ms_per_frame}  # fmt: skip


def add_time_ratio(rows: list[dict[str, Any]]) -> None:
    """Set each row's ``time_ratio`` to its time per frame over ByteTrack's (default settings) in the same run."""
    ref = next((r["ms_per_frame"] for r in rows if r["tracker"] == REFERENCE), None)
    for r in rows:
        r["time_ratio"] = None if ref is None else r["ms_per_frame"] / ref


def format_table(rows: list[dict[str, Any]]) -> str:
    """The benchmark table as aligned text (Markdown pipe table)."""
    head = ["tracker", *METRIC_KEYS, "ms/frame", "x ByteTrack"]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    for r in rows:
        cells = [r["tracker"]]
        cells += [f"{r[k]:.2f}" if k not in ("IDSW", "FP", "FN") else str(int(r[k])) for k in METRIC_KEYS]
        cells.append(f"{r['ms_per_frame']:.3f}")
        cells.append("-" if r.get("time_ratio") is None else f"{r['time_ratio']:.2f}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
