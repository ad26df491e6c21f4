"""Back-end benchmark: every tracker on the same detections, in one process, scored with TrackEval.

A tracker is named by a spec string:

- ``sctmot`` (SCT-MOT with its configured predictor, SMTP by default), ``sctmot+kalman``,
  ``sctmot+cv``, ``sctmot+eqmotion``, ... (``+NAME`` swaps the motion predictor: the ablation rows);
- any other tracker of :data:`~sctmot.tracking.TRACKERS`: the baselines of :mod:`sctmot.tracking.baselines`
  (``bytetrack``, ``ocsort``, ``hybridsort``, ``botsort``, ``deepocsort``, ``rf-sort``, ``rf-bytetrack``,
  ``rf-ocsort``) with their library defaults.

Back-end time is the time spent inside ``update`` calls only (detections are parsed before the
clock starts), per frame, and reported as a ratio to ByteTrack measured in the same run.

With training ground truth (``tune_on``), each tracker's main thresholds are also tuned by a small
grid search (each tracker's ``search_space``) maximising the mean HOTA over several perturbation presets of
that training gt, and a "tuned" row is added per tracker.

Example:
    >>> parse_trackers("sctmot+kalman,bytetrack")[0]
    TrackerSpec(label='sctmot+kalman', name='sctmot', predictor='kalman', params={})
"""

from __future__ import annotations

import itertools
import json
import platform
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from sctmot.bench import DEFAULT_TRACKERS
from sctmot.bench.timer import Stopwatch
from sctmot.config import comma_names
from sctmot.detections.perturb import perturb_detections
from sctmot.errors import SctmotError
from sctmot.eval import METRIC_KEYS, evaluate_tables
from sctmot.io.mot import MotTable, SeqInfo, discover_sequences, read_sequence_detections
from sctmot.io.report import Column, format_table
from sctmot.io.splits import select_split
from sctmot.motion import PREDICTORS, MotionPredictor
from sctmot.tracking import TRACKERS, Tracker, TrackerConfig
from sctmot.tracking.cmc import CameraMotion, CMCConfig
from sctmot.tracking.sequence import frame_arrays, track_frames

NOTES = (
    "Baselines run with their library defaults unless marked tuned: boxmot 25.0.0 ByteTrack, OcSort, HybridSort, "
    "BotSort, DeepOcSort (use_embeddings=False, camera-motion compensation off, no ReID weights) and roboflow "
    "trackers (rf-*). sctmot+X replaces SMTP by predictor X. Time = seconds inside update() per frame; "
    "'x ByteTrack' is the ratio to default ByteTrack in this run."
)

#: The reference tracker for the time ratio.
REFERENCE = "bytetrack"

NOTES_TUNED = (
    "Tuned rows: each tracker's search_space (sctmot.tracking.TRACKERS) searched for the best mean HOTA on training "
    "sequences (never the scored ones), on the perturb presets (seed 0) or detector output listed here:"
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
    specs = []
    for item in comma_names(text, "--trackers", "sctmot,bytetrack"):
        name, _, predictor = item.partition("+")
        if name not in TRACKERS or (predictor and not TRACKERS.get(name).motion_swappable):
            swappable = [f"{n}+PREDICTOR" for n in TRACKERS.names() if TRACKERS.get(n).motion_swappable]
            raise SctmotError(f"unknown tracker {item!r}; known: {', '.join([*TRACKERS.names(), *swappable])}")
        if predictor and predictor not in PREDICTORS:  # when parsed, not when its row comes up
            raise SctmotError(f"--trackers {item!r}: unknown motion predictor {predictor!r}; known: "
                              f"{', '.join(PREDICTORS.names())}")  # fmt: skip
        specs.append(TrackerSpec(item, name, predictor or None))
    return specs


class TrackerFactory:
    """Builds a fresh tracker per sequence for a spec from :data:`~sctmot.tracking.TRACKERS`.

    Args:
        base_config: the sctmot rows' settings, which the specs' params override.
        weights: weights file per learned predictor name (others use their bundled weights), e.g.
            ``{"smtp": "runs/smtp.safetensors"}``; applies to ``sctmot+NAME`` rows too.
    """

    def __init__(self, base_config: TrackerConfig | None = None, weights: dict[str, str] | None = None) -> None:
        self.base_config = base_config or TrackerConfig()
        self.weights = dict(weights or {})
        self._warm: set[int] = set()

    def params(self, spec: TrackerSpec) -> dict[str, Any]:
        """``spec``'s tracker parameters, with the predictor swap and the ``weights`` of its learned predictor."""
        if not TRACKERS.get(spec.name).motion_swappable:
            return dict(spec.params)
        swap: dict[str, Any] = {}
        if spec.predictor is not None:
            swap = {"predictor": spec.predictor, "weights": None}
        name = swap.get("predictor", self.base_config.predictor)
        if name in self.weights:
            swap["weights"] = self.weights[name]
        return {**swap, **spec.params}

    def warm(self, predictor: MotionPredictor) -> MotionPredictor:
        """One untimed call per predictor, so one-off library start-up (torch thread pool, oneDNN kernels) is not
        charged to the first row's per-frame time."""
        if id(predictor) not in self._warm:
            pos = np.linspace(100.0, 200.0, 2 * predictor.history * 2).reshape(1, 2, predictor.history, 2)
            predictor.predict(pos, np.ones((1, 2), bool), (640, 384), sizes=np.full_like(pos, 10.0))
            self._warm.add(id(predictor))
        return predictor

    def __call__(self, spec: TrackerSpec, info: SeqInfo) -> Tracker:
        cls = TRACKERS.get(spec.name)
        params = self.params(spec)
        config = self.base_config if cls.motion_swappable else None
        tracker = cls.from_params((info.im_width, info.im_height), params, config)
        if cls.motion_swappable:
            self.warm(tracker.motion.predictor)
        return tracker


class TimedTracker:
    """A tracker whose ``update`` calls are timed by ``stopwatch`` (the back-end time of the table)."""

    def __init__(self, tracker: Tracker, stopwatch: Stopwatch) -> None:
        self.tracker, self.stopwatch = tracker, stopwatch

    def update(self, dets: np.ndarray, embeddings: np.ndarray | None = None, frame: int | None = None) -> np.ndarray:
        with self.stopwatch:
            return self.tracker.update(dets, embeddings, frame)

    def reset(self) -> None:
        self.tracker.reset()

    def __getattr__(self, name: str) -> Any:  # the wrapped tracker's other methods (apply_camera_motion, ...)
        return getattr(self.tracker, name)


@dataclass
class RunResult:
    """Results of one tracker over a set of sequences."""

    results: dict[str, MotTable]
    seconds: float
    frames: int

    @property
    def ms_per_frame(self) -> float:
        return 1000.0 * self.seconds / max(self.frames, 1)


class TimedCMC(CameraMotion):
    """Camera-motion estimates timed by ``stopwatch`` (with the tracker's: the back-end time of a row)."""

    def __init__(self, config: CMCConfig, stopwatch: Stopwatch) -> None:
        super().__init__(config)
        self.stopwatch = stopwatch

    def estimate(self, image: np.ndarray, boxes: np.ndarray | None = None) -> np.ndarray:
        with self.stopwatch:
            return super().estimate(image, boxes)


def run_tracker(
    make: Callable[[SeqInfo], Tracker],
    frames: dict[str, tuple[list[np.ndarray], SeqInfo]],
    cmc: CMCConfig | None = None,
    image_dirs: dict[str, Path] | None = None,
    embeddings: SequenceEmbeddings | None = None,
) -> RunResult:
    """Run a fresh tracker per sequence; time only the ``update`` calls (and the camera-motion estimates).

    Args:
        make: builds the tracker for a sequence.
        frames: ``{sequence: (per-frame detection arrays, seqinfo)}`` from :func:`frame_arrays`.
        cmc: camera-motion compensation for the sequences of ``image_dirs`` (their frames are read, untimed).
        image_dirs: ``{sequence: MOT sequence folder with images}``.
        embeddings: appearance embeddings of the detections (:class:`SequenceEmbeddings`); their computing time
            is added to the row's.
    """
    from sctmot.io.frames import MotSequenceSource

    results, stopwatch, n = {}, Stopwatch(), 0
    for seq, (per_frame, info) in frames.items():
        tracker = TimedTracker(make(info), stopwatch)
        embeds = None if embeddings is None else embeddings.of(seq, per_frame)
        if cmc is not None and cmc.method != "none" and seq in (image_dirs or {}):
            images = (img for _, img in MotSequenceSource(image_dirs[seq]))
            results[seq] = track_frames(
                tracker, per_frame, images=images, cmc=TimedCMC(cmc, stopwatch), embeddings=embeds
            )
        else:
            results[seq] = track_frames(tracker, per_frame, embeddings=embeds)
        n += len(per_frame)
    extra = 0.0 if embeddings is None else sum(embeddings.seconds[s] for s in frames)
    return RunResult(results, stopwatch.seconds + extra, n)


class SequenceEmbeddings:
    """The appearance branch's embeddings of each sequence's detections, computed once (timed) and reused by every
    sctmot row and tuning trial on the same detections.

    Args:
        appearance: an :class:`~sctmot.models.appearance.AppearanceBranch`.
        image_dirs: ``{sequence: MOT sequence folder with images}``.
        high_thresh: the detections scored at or above it are embedded.
    """

    def __init__(self, appearance: Any, image_dirs: dict[str, Path], high_thresh: float) -> None:
        self.appearance = appearance
        self.image_dirs = image_dirs
        self.high_thresh = high_thresh
        self.seconds: dict[str, float] = {}
        self._cache: dict[str, list[np.ndarray | None]] = {}

    def of(self, seq: str, per_frame: list[np.ndarray]) -> list[np.ndarray | None] | None:
        """The embeddings of ``seq``'s detections ``per_frame`` (``None`` for a sequence without images)."""
        from sctmot.io.frames import MotSequenceSource
        from sctmot.tracking.sequence import sequence_embeddings

        if seq not in self.image_dirs:
            self.seconds.setdefault(seq, 0.0)
            return None
        if seq not in self._cache:
            timed = TimedAppearance(self.appearance, Stopwatch())  # the embedding only, not the frames' decoding
            frames = MotSequenceSource(self.image_dirs[seq])
            self._cache[seq] = sequence_embeddings(timed, frames, per_frame, self.high_thresh)
            self.seconds[seq] = timed.stopwatch.seconds
        return self._cache[seq]


class TimedAppearance:
    """An appearance branch whose ``embed`` calls are timed by ``stopwatch`` (what an sctmot row pays per frame)."""

    def __init__(self, appearance: Any, stopwatch: Stopwatch) -> None:
        self.appearance = appearance
        self.config = appearance.config
        self.stopwatch = stopwatch

    def embed(self, image: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        with self.stopwatch:
            return self.appearance.embed(image, boxes)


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
    seqs = pick_sequences(select_split(discover_sequences(gt_root), split), limit)
    gts = {s.name: (s.load_gt(), s.info) for s in seqs}
    frames = {}
    if det_dir is not None:
        dets = read_sequence_detections(seqs, det_dir)
        frames = {s.name: (frame_arrays(dets[s.name], s.info.seq_length), s.info) for s in seqs}
    return gts, frames


def pick_sequences(seqs: list, limit: int | None) -> list:
    """``limit`` of ``seqs`` evenly spread over their (sorted) order; all of them when ``limit`` is ``None``."""
    if limit is None or limit >= len(seqs):
        return list(seqs)
    return [seqs[i] for i in np.linspace(0, len(seqs) - 1, max(limit, 1)).round().astype(int)]


def grid(name: str) -> list[dict[str, Any]]:
    """Every parameter combination of tracker ``name``'s ``search_space``."""
    g = TRACKERS.get(name).search_space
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
    frame_sets: dict[str, dict[str, tuple[list[np.ndarray], SeqInfo]]] | None = None,
    cmc: CMCConfig | None = None,
    image_dirs: dict[str, Path] | None = None,
    embeddings: SequenceEmbeddings | None = None,
) -> tuple[dict[str, Any], list[tuple[dict[str, Any], float]]]:
    """Grid-search ``spec``'s main thresholds for the best mean HOTA over ``presets`` of ``gts``.

    ``frame_sets`` (name -> :func:`run_tracker` input) replaces the perturbed presets, e.g. with a detector's
    output on training sequences; ``cmc`` and ``image_dirs`` are :func:`run_tracker`'s, for the trackers that use
    camera-motion compensation (``motion_swappable``: sctmot); ``embeddings`` (from :func:`row_embeddings`) are
    passed to every trial.

    Returns:
        The best parameters and every ``(params, mean HOTA)`` tried.
    """
    per_preset = frame_sets if frame_sets is not None else {p: perturbed_frames(gts, p, seed) for p in presets}
    tried = []
    for params in grid(spec.name):
        trial = replace(spec, params={**spec.params, **params})
        own = cmc if TRACKERS.get(spec.name).motion_swappable else None
        runs = [
            run_tracker(lambda info, t=trial: factory(t, info), frames, own, image_dirs, embeddings)
            for frames in per_preset.values()
        ]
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


def format_rows(rows: list[dict[str, Any]]) -> str:
    """The benchmark table as a Markdown pipe table."""
    counts = ("IDSW", "FP", "FN")
    cols = [Column("tracker", fmt="")]
    cols += [Column(k, fmt=lambda v: str(int(v))) if k in counts else Column(k) for k in METRIC_KEYS]
    cols += [Column("ms_per_frame", "ms/frame", fmt=".3f"), Column("time_ratio", "x ByteTrack", fmt=".2f")]
    return format_table(rows, cols, markdown=True)


@dataclass
class BackendReport:
    """What :func:`run_backend` measured: the rows (one per tracker, tuned ones after), the tuned parameters
    (``{tracker: {"params", "grid", "presets", "sequences"}}``), the scored sequences and frame count."""

    rows: list[dict[str, Any]]
    tuned: dict[str, dict[str, Any]]
    sequences: list[str]
    frames: int

    def to_json(self) -> dict[str, Any]:
        return {
            "rows": self.rows,
            "tuned": self.tuned,
            "notes": NOTES,
            "sequences": self.sequences,
            "frames": self.frames,
            "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "machine": platform.platform(),
        }

    def format(self) -> str:
        """The table, the notes and, when there are tuned rows, how each tracker was tuned."""
        lines = [format_rows(self.rows), f"\n{len(self.sequences)} sequences, {self.frames} frames. {NOTES}"]
        if self.tuned:
            lines.append(NOTES_TUNED)
            for name, t in self.tuned.items():
                how = (
                    f"presets {','.join(t['presets'])}, {t['sequences']} sequences"
                    if "sequences" in t
                    else "search settings not recorded in its --params-from file"
                )
                lines.append(f"  tuned {name}: {t['params']} ({how})")
        return "\n".join(lines)


def load_tuned(paths: Iterable[Path]) -> dict[str, dict[str, Any]]:
    """The tuned parameters stored in earlier ``--json`` reports (later files win)."""
    from sctmot.textfile import read_text_file

    tuned: dict[str, dict[str, Any]] = {}
    for path in paths:
        if not Path(path).is_file():
            raise SctmotError(f"{path}: no such file")
        try:
            found = json.loads(read_text_file(path)).get("tuned")
        except (json.JSONDecodeError, AttributeError) as exc:
            raise SctmotError(f"{path}: not a bench backend JSON report ({exc})") from None
        if found is None:
            raise SctmotError(f"{path}: not a bench backend JSON report (it has no 'tuned' table)")
        if not isinstance(found, dict) or not all(isinstance(v, dict) for v in found.values()):
            raise SctmotError(f"{path}: not a bench backend JSON report ('tuned' is not a table of settings)")
        if not found:
            raise SctmotError(f"{path}: its 'tuned' table is empty (a report of a run with --tune-on holds one)")
        tuned.update(found)
    return tuned


def run_backend(
    gt_root: Path,
    detections: Path,
    trackers: str = DEFAULT_TRACKERS,
    split: str = "all",
    config: TrackerConfig | None = None,
    weights: dict[str, str] | None = None,
    tune_on: Path | None = None,
    tune_presets: Iterable[str] = ("easy", "medium", "hard"),
    tune_seqs: int = 8,
    tuned: dict[str, dict[str, Any]] | None = None,
    progress: bool = True,
    tune_detections: Path | None = None,
    cmc: CMCConfig | None = None,
    appearance: Any = None,
) -> BackendReport:
    """Every tracker of ``trackers`` on the same detections, scored with TrackEval, timed in one process.

    Args:
        gt_root: dataset root with the gt of the scored sequences.
        detections: folder of ``<SEQ>.txt`` detection files.
        trackers: comma-separated specs (:func:`parse_trackers`).
        split: gt split to score.
        config: the sctmot rows' :class:`~sctmot.tracking.TrackerConfig`.
        weights: weights file per learned predictor name, for every sctmot row.
        tune_on: training gt root: also add one tuned row per tracker (its grid on ``tune_seqs`` sequences of
            the root's ``uavswarm-train`` split, mean HOTA over ``tune_presets`` perturbations, seed 0).
        tuned: tuned parameters reused from earlier reports (:func:`load_tuned`); no tuning then.
        progress: tqdm bars.
        tune_detections: tune on these detection files of ``tune_on``'s sequences (all of them, e.g. a
            detector's output on a training split) instead of on perturbations of its uavswarm-train split.
        cmc: camera-motion compensation for the sctmot rows on sequences with images (as the pipeline does);
            ``None`` tracks without it.
        appearance: an appearance branch giving the sctmot rows M_A, and the ``uses_embeddings`` baselines their
            ReID input, on sequences with images (its time per frame is part of those rows'); ``None``: none.
    """
    from tqdm import tqdm

    specs = parse_trackers(trackers)
    gts, frames = load_bench_inputs(gt_root, detections, split)
    factory = TrackerFactory(config, weights)
    search = tuned is None
    tuned = dict(tuned or {})
    if not search and not {spec.name for spec in specs} & set(tuned):
        raise SctmotError(f"--params-from holds tuned settings of {', '.join(sorted(tuned))}, none of which is "
                          f"in --trackers {trackers}")  # fmt: skip
    tune_embeds: dict[float, SequenceEmbeddings] = {}
    if tune_on is not None and search:
        sets = None
        if tune_detections is not None:
            train, train_frames = load_bench_inputs(tune_on, tune_detections, "all", limit=tune_seqs)
            presets, sets = ["detections"], {"detections": train_frames}
        else:
            train, _ = load_bench_inputs(tune_on, None, "uavswarm-train", limit=tune_seqs)
            presets = [p for p in tune_presets if p]
        for spec in tqdm(specs, desc="tune", unit="tracker", leave=False, disable=not progress):
            if spec.name in tuned:
                continue  # sctmot is tuned once (first sctmot row's predictor); its ablation rows share it
            log = tqdm.write if progress else None
            dirs = _image_dirs(tune_on) if sets is not None and (cmc is not None or appearance is not None) else None
            emb = row_embeddings(spec, factory, appearance, dirs, tune_embeds, tuning=True)
            best, tried = tune(spec, factory, train, presets, progress=log, frame_sets=sets, cmc=cmc, image_dirs=dirs,
                               embeddings=emb)  # fmt: skip
            grid_rows = [{"params": p, "mean_HOTA": h} for p, h in tried]
            tuned[spec.name] = {"params": best, "grid": grid_rows, "presets": presets, "sequences": len(train)}
    rows_specs: list[TrackerSpec] = list(specs)
    with_tuned_row: set[str] = set()
    for spec in specs:  # one tuned row per tracker (sctmot: its first row; ablations keep the defaults)
        if spec.name in tuned and tuned[spec.name]["params"] and spec.name not in with_tuned_row:
            with_tuned_row.add(spec.name)
            rows_specs.append(replace(spec, label=f"{spec.label} (tuned)", params=tuned[spec.name]["params"]))
    rows = []
    dirs = _image_dirs(gt_root) if cmc is not None or appearance is not None else None
    score_embeds: dict[float, SequenceEmbeddings] = {}
    for spec in tqdm(rows_specs, desc="bench", unit="tracker", leave=False, disable=not progress):
        swappable = TRACKERS.get(spec.name).motion_swappable
        emb = row_embeddings(spec, factory, appearance, dirs, score_embeds)
        run = run_tracker(lambda info, s=spec: factory(s, info), frames, cmc if swappable else None, dirs, emb)
        rows.append(score_row(spec, run, gts))
    add_time_ratio(rows)
    return BackendReport(rows, tuned, sorted(gts), sum(len(f) for f, _ in frames.values()))


def row_embeddings(
    spec: TrackerSpec,
    factory: TrackerFactory,
    appearance: Any,
    dirs: dict[str, Path] | None,
    cache: dict[float, SequenceEmbeddings],
    tuning: bool = False,
) -> SequenceEmbeddings | None:
    """The embeddings a row (or, with ``tuning``, a tracker's grid search) gets, shared through ``cache`` by
    embedding threshold: sctmot rows embed from their ``high_thresh`` (a grid search from its lowest, so no trial
    meets an unembedded confident detection); trackers with ``uses_embeddings`` (BoT-SORT / Deep OC-SORT fed our
    embeddings) embed every detection; the others get none."""
    if appearance is None or not dirs:
        return None
    cls = TRACKERS.get(spec.name)
    if getattr(cls, "uses_embeddings", False):
        low = 0.0
    elif cls.motion_swappable:
        highs = [p["high_thresh"] for p in grid(spec.name) if "high_thresh" in p] if tuning else []
        low = min([config_of(factory, spec).high_thresh, *highs])
    else:
        return None
    return cache.setdefault(low, SequenceEmbeddings(appearance, dirs, low))


def config_of(factory: TrackerFactory, spec: TrackerSpec) -> TrackerConfig:
    """The :class:`~sctmot.tracking.TrackerConfig` an sctmot row runs with (the factory's, with its params)."""
    from sctmot.config import with_overrides

    return with_overrides(factory.base_config, factory.params(spec), "tracker params")


def _image_dirs(root: Path) -> dict[str, Path]:
    """``{name: folder}`` of the sequences under ``root`` that have images."""
    return {s.name: s.path for s in discover_sequences(root) if s.has_images}
