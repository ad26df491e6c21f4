"""Tracking metrics (HOTA/DetA/AssA, CLEAR MOTA, Identity IDF1) through TrackEval 1.3.0.

TrackEval scores only gt class 1 ("pedestrian") and expects its own folder layout. This wrapper
validates the inputs with the strict :mod:`sctmot.io.mot` readers, writes a private TrackEval
layout into a temporary folder with every gt row set to class 1 (gt rows with ``conf == 0`` stay
ignored, as in MOTChallenge), and runs TrackEval's per-sequence evaluation and its sequence
combination in this process, with TrackEval's prints silenced.

The returned shape (also the ``sctmot eval --json`` file)::

    {"sequences": {SEQ: {"HOTA": .., "DetA": .., "AssA": .., "MOTA": .., "IDF1": ..,
                         "IDSW": int, "FP": int, "FN": int}},
     "combined": {...same keys...}}

Scores are percentages (0-100) as papers report them; HOTA/DetA/AssA are TrackEval's averages
over the 19 localisation thresholds; ``combined`` is TrackEval's ``COMBINED_SEQ`` (detection-weighted; CLEAR
from the summed counts). MOTA is NaN (``null`` in JSON, ``-`` in the table) where there is no gt box to score.

Example:
    >>> import tempfile, pathlib
    >>> from sctmot.io import MotTable, SeqInfo, write_gt, write_results, write_seqinfo
    >>> root = pathlib.Path(tempfile.mkdtemp())
    >>> gt = MotTable.from_arrays(frame=[1, 2], ids=[1, 1], boxes=[[10, 10, 8, 8], [11, 10, 8, 8]])
    >>> write_seqinfo(SeqInfo("S1", 2, 64, 48), root / "gt" / "S1" / "seqinfo.ini")
    >>> write_gt(gt, root / "gt" / "S1" / "gt" / "gt.txt"); write_results(gt, root / "res" / "S1.txt")
    >>> evaluate_mot(root / "gt", root / "res")["combined"]["HOTA"]
    100.0
"""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
import warnings
from collections.abc import Callable, Mapping
from collections.abc import Sequence as SequenceABC
from pathlib import Path
from typing import Any

import numpy as np

from sctmot.errors import SctmotError
from sctmot.io.mot import MotTable, SeqInfo, discover_sequences, read_results

__all__ = [
    "METRIC_KEYS",
    "EvalWarning",
    "MissingResultWarning",
    "UnmatchedResultWarning",
    "evaluate_mot",
    "evaluate_tables",
    "load_eval_inputs",
    "summarize_trackeval",
]

#: The keys of every per-sequence and combined score dict, in table order.
METRIC_KEYS: tuple[str, ...] = ("HOTA", "DetA", "AssA", "MOTA", "IDF1", "IDSW", "FP", "FN")
_COUNT_KEYS = ("IDSW", "FP", "FN")
_TRACKER = "sctmot"
_CLASS = "pedestrian"  # TrackEval's only MOTChallenge class (gt class 1); our UAVs are written as it.


class EvalWarning(UserWarning):
    """Base of the warnings :func:`evaluate_mot` gives about its inputs (the CLI prints them as one line)."""


class MissingResultWarning(EvalWarning):
    """A sequence has no result file; it is scored as an empty result (every gt box a miss)."""


class UnmatchedResultWarning(EvalWarning):
    """A result file names no gt sequence (e.g. a misspelt name); it is not scored."""


def summarize_trackeval(res: Mapping[str, Mapping[str, object]]) -> dict[str, float | int]:
    """Our score dict from one TrackEval result ``{"HOTA": {...}, "CLEAR": {...}, "Identity": {...}}``.

    Example:
        >>> r = {"HOTA": {"HOTA": np.ones(19), "DetA": np.ones(19), "AssA": np.ones(19)},
        ...      "CLEAR": {"MOTA": 1.0, "IDSW": 0, "CLR_FP": 0, "CLR_FN": 0}, "Identity": {"IDF1": 1.0}}
        >>> summarize_trackeval(r)["HOTA"], summarize_trackeval(r)["FN"]
        (100.0, 0)
    """
    hota, clear, ident = res["HOTA"], res["CLEAR"], res["Identity"]
    return {
        "HOTA": 100.0 * float(np.mean(hota["HOTA"])),  # type: ignore[call-overload]
        "DetA": 100.0 * float(np.mean(hota["DetA"])),  # type: ignore[call-overload]
        "AssA": 100.0 * float(np.mean(hota["AssA"])),  # type: ignore[call-overload]
        "MOTA": 100.0 * float(clear["MOTA"]),  # type: ignore[arg-type]
        "IDF1": 100.0 * float(ident["IDF1"]),  # type: ignore[arg-type]
        "IDSW": int(clear["IDSW"]),  # type: ignore[call-overload]
        "FP": int(clear["CLR_FP"]),  # type: ignore[call-overload]
        "FN": int(clear["CLR_FN"]),  # type: ignore[call-overload]
    }


def _write_trackeval_rows(table: MotTable, path: Path) -> None:
    """``frame,id,x,y,w,h,conf,1,1,-1`` at full precision: class 1 for every row (TrackEval reads columns 0-7).

    Ids are relabelled to ``0..n-1`` (the metrics do not depend on id values; TrackEval allocates an
    array of size ``max id + 1``).
    """
    ones = np.ones(len(table))
    ids = np.unique(table.ids, return_inverse=True)[1].reshape(-1)
    a = np.column_stack([table.frame, ids, table.boxes, table.score, ones, ones, -ones])
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(path, a.reshape(-1, 10), fmt="%.10g", delimiter=",")


def evaluate_tables(
    gts: Mapping[str, tuple[MotTable, SeqInfo]],
    results: Mapping[str, MotTable],
    progress: Callable[[str], None] | None = None,
    switches: list | None = None,
) -> dict[str, dict]:
    """Score in-memory tables (the core of :func:`evaluate_mot`; no file reading on our side).

    Args:
        gts: ``{sequence name: (gt table, seqinfo)}``; every gt row counts as class 1.
        results: ``{sequence name: result table}``; a missing name is scored as an empty result.
        progress: called with each sequence name after it is scored (e.g. a tqdm update).
        switches: a list to extend with every sequence's identity switches
            (:class:`~sctmot.eval.switches.IdentitySwitch`, as many as its IDSW), from the data TrackEval scored.

    Returns:
        ``{"sequences": {name: scores}, "combined": scores}`` with the keys of :data:`METRIC_KEYS`.

    Raises:
        SctmotError: no sequence, a row outside the sequence's frames, or a duplicate id in a frame.
    """
    if not gts:
        raise SctmotError("no sequence to evaluate")
    import trackeval  # heavy import, only when scoring

    quiet = contextlib.redirect_stdout(io.StringIO())  # TrackEval prints; reusable, so wrap only its calls
    with tempfile.TemporaryDirectory(prefix="sctmot-eval-") as tmp:
        root = Path(tmp)
        for name, (gt, info) in gts.items():
            _write_trackeval_rows(gt, root / "gt" / f"{name}.txt")
            res = results.get(name, MotTable.empty())
            for what, t in (("gt", gt), ("results", res)):
                if len(t) and (int(t.frame.min()) < 1 or int(t.frame.max()) > info.seq_length):
                    raise SctmotError(f"{what} for {name}: frames must lie in 1..{info.seq_length} (seqLength)")
            _write_trackeval_rows(res, root / "trackers" / _TRACKER / f"{name}.txt")
        with quiet:
            dataset = trackeval.datasets.MotChallenge2DBox(
                {
                    "GT_FOLDER": str(root / "gt"),
                    "TRACKERS_FOLDER": str(root / "trackers"),
                    "GT_LOC_FORMAT": "{gt_folder}/{seq}.txt",
                    "TRACKER_SUB_FOLDER": "",
                    "TRACKERS_TO_EVAL": [_TRACKER],
                    "SKIP_SPLIT_FOL": True,
                    "SEQ_INFO": {name: info.seq_length for name, (_, info) in gts.items()},
                    "PRINT_CONFIG": False,
                    # Preprocessing only drops tracker boxes matched to distractor gt classes and gt rows that are
                    # conf 0 or not class 1; with every gt row written as class 1 the only effect left is the conf-0
                    # filter, which TrackEval applies without preprocessing too. Same numbers, ~15% faster.
                    "DO_PREPROC": False,
                }
            )
        no_print = {"PRINT_CONFIG": False}
        metrics = [
            trackeval.metrics.HOTA(no_print),
            trackeval.metrics.CLEAR(no_print),
            trackeval.metrics.Identity(no_print),
        ]
        names = [m.get_name() for m in metrics]
        per_seq: dict[str, dict] = {}
        for name in gts:
            try:
                with quiet:
                    raw = dataset.get_raw_seq_data(_TRACKER, name)
                    data = dataset.get_preprocessed_seq_data(raw, _CLASS)
                    per_seq[name] = {n: m.eval_sequence(data) for n, m in zip(names, metrics, strict=True)}
            except trackeval.utils.TrackEvalException as exc:  # e.g. duplicate ids in an in-memory table
                raise SctmotError(f"{name}: TrackEval cannot score it: {exc}") from None
            if switches is not None:
                switches += _switches(name, data, gts[name][0], results.get(name, MotTable.empty()))
            if progress is not None:
                progress(name)
        with quiet:
            combined = {
                n: m.combine_sequences({s: r[n] for s, r in per_seq.items()})
                for n, m in zip(names, metrics, strict=True)
            }
    return {
        "sequences": {name: _mota_defined(summarize_trackeval(r), r["CLEAR"]) for name, r in per_seq.items()},
        "combined": _mota_defined(summarize_trackeval(combined), combined["CLEAR"]),
    }


def _switches(name: str, data: Mapping[str, Any], gt: MotTable, res: MotTable) -> list:
    """:func:`~sctmot.eval.switches.clear_switches` of one scored sequence, with its original ids: TrackEval numbers
    the ids of the kept rows (gt conf != 0; every result row) in sorted order, as :func:`_write_trackeval_rows`
    wrote them."""
    from sctmot.eval.switches import clear_switches

    return clear_switches(data, np.unique(gt.ids[gt.score != 0]), np.unique(res.ids), name)


def _mota_defined(scores: dict[str, float | int], clear: Mapping[str, Any]) -> dict[str, float | int]:
    """``scores`` with MOTA = 1 - (FN + FP + IDSW) / GT recomputed from the CLEAR counts, NaN where there is no
    considered gt box (GT = 0: MOTA is undefined).

    TrackEval leaves MOTA at 0 for a sequence without gt boxes, and its combination (sums of the counts over the
    sequences) divides by ``max(1, GT)``: a set of sequences without gt and 60 false positives scored MOTA -6000 %
    next to rows of 0. The combined value stays the count-weighted one (false positives on a sequence without gt
    still count wherever some sequence has gt).
    """
    n_gt = int(clear["CLR_TP"]) + int(clear["CLR_FN"])
    errors = int(clear["CLR_FN"]) + int(clear["CLR_FP"]) + int(clear["IDSW"])
    return {**scores, "MOTA": 100.0 * (1.0 - errors / n_gt) if n_gt else float("nan")}


def load_eval_inputs(
    gt_root: str | Path, results_dir: str | Path, sequences: SequenceABC[str] | None = None
) -> tuple[dict[str, tuple[MotTable, SeqInfo]], dict[str, MotTable]]:
    """Read and validate the gt and result files of :func:`evaluate_mot` (the arguments of :func:`evaluate_tables`).

    Raises:
        SctmotError: missing folders or unknown sequence names.
        InputFileError: a malformed gt or result file ("file:line: problem").

    Warns:
        MissingResultWarning: for every sequence without a result file (left out of the results).
        UnmatchedResultWarning: when ``sequences`` is None, for every ``*.txt`` naming no gt sequence.
    """
    results_dir = Path(results_dir)
    if not results_dir.is_dir():
        raise SctmotError(f"{results_dir}: no such results directory")
    seqs = discover_sequences(gt_root, sequences)
    gts = {s.name: (s.load_gt(), s.info) for s in seqs}
    results: dict[str, MotTable] = {}
    for s in seqs:
        path = results_dir / f"{s.name}.txt"
        if path.is_file():
            results[s.name] = read_results(path, s.info)
        else:
            warnings.warn(f"{path}: no result file for {s.name}; scored as empty", MissingResultWarning, stacklevel=3)
    if sequences is None:
        for path in sorted(results_dir.glob("*.txt")):
            if path.stem not in gts:
                warnings.warn(f"{path}: no gt sequence {path.stem!r}; not scored", UnmatchedResultWarning, stacklevel=3)
    return gts, results


def evaluate_mot(
    gt_root: str | Path,
    results_dir: str | Path,
    sequences: SequenceABC[str] | None = None,
) -> dict[str, dict]:
    """Score ``results_dir/<SEQ>.txt`` against ``gt_root/<SEQ>/gt/gt.txt`` with TrackEval.

    Args:
        gt_root: a dataset root (folder of MOTChallenge sequence folders) or one sequence folder.
        results_dir: folder of MOT result files named after the sequences.
        sequences: evaluate only these sequence names (default: every sequence under ``gt_root``).

    Returns:
        ``{"sequences": {SEQ: {...}}, "combined": {...}}``, scores in percent, IDSW/FP/FN ints
        (keys :data:`METRIC_KEYS`).

    Raises:
        SctmotError: missing folders or unknown sequence names.
        InputFileError: a malformed gt or result file ("file:line: problem").

    Warns:
        MissingResultWarning: for every sequence without a result file (scored as empty).
        UnmatchedResultWarning: when ``sequences`` is None, for every ``*.txt`` naming no gt sequence.

    Example:
        >>> evaluate_mot("UAVSwarm/train", "runs/res", ["UAVSwarm-01"])["combined"]["IDF1"]  # doctest: +SKIP
        100.0
    """
    for name, value in (("gt_root", gt_root), ("results_dir", results_dir)):
        if not isinstance(value, str | os.PathLike):
            raise TypeError(f"evaluate_mot: {name} must be a folder path, got {type(value).__name__}")
    return evaluate_tables(*load_eval_inputs(gt_root, results_dir, sequences))


def format_scores(scores: Mapping[str, Any]) -> str:
    """The per-sequence + COMBINED table printed by ``sctmot eval``.

    Example:
        >>> row = {"HOTA": 100.0, "DetA": 100.0, "AssA": 100.0, "MOTA": 100.0, "IDF1": 100.0,
        ...        "IDSW": 0, "FP": 0, "FN": 0}
        >>> print(format_scores({"sequences": {"S1": row}, "combined": row}).splitlines()[-1])
        COMBINED  100.00  100.00  100.00  100.00  100.00     0     0     0
    """
    from sctmot.io.report import Column, format_table

    rows = [{"sequence": n, **r} for n, r in {**scores["sequences"], "COMBINED": scores["combined"]}.items()]
    width = max(len("sequence"), *(len(r["sequence"]) for r in rows))
    cols = [Column("sequence", width=width, fmt="", align="<")]
    score = lambda v: "-" if v is None or v != v else f"{v:.2f}"  # noqa: E731  (NaN: undefined, e.g. MOTA, no gt)
    cols += [Column(k, width=6, fmt="d") if k in ("IDSW", "FP", "FN") else Column(k, fmt=score) for k in METRIC_KEYS]
    return format_table(rows, cols)
