"""Evaluation: TrackEval tracking metrics and perturbed-ground-truth detections."""

from sctmot.eval.mot_metrics import (
    METRIC_KEYS,
    EvalWarning,
    MissingResultWarning,
    UnmatchedResultWarning,
    evaluate_mot,
    evaluate_tables,
    load_eval_inputs,
)
from sctmot.eval.perturb import (
    PERTURB_PRESETS,
    PerturbConfig,
    expected_stats,
    perturb_detections,
    perturb_with_sources,
    resolve_perturb_config,
)

__all__ = [
    "METRIC_KEYS",
    "PERTURB_PRESETS",
    "EvalWarning",
    "MissingResultWarning",
    "UnmatchedResultWarning",
    "PerturbConfig",
    "evaluate_mot",
    "evaluate_tables",
    "load_eval_inputs",
    "expected_stats",
    "perturb_detections",
    "perturb_with_sources",
    "resolve_perturb_config",
]
