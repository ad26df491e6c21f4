"""Every score: tracking metrics (TrackEval), forecast ADE/FDE and detector AP/recall.

- :mod:`sctmot.eval.mot_metrics`: HOTA, DetA, AssA, MOTA, IDF1, IDSW, FP, FN (``sctmot eval``);
- :mod:`sctmot.eval.forecast`: ADE/FDE of motion predictors on ground-truth windows (``sctmot forecast``);
- :mod:`sctmot.eval.detection`: AP50, AP50:95 and recall per size bin of the detector (``sctmot eval-detector``;
  imported on its own, it needs torch).

The perturbed-ground-truth detections live in :mod:`sctmot.detections`; ``perturb_detections`` and its
helpers are re-exported here for code written against sctmot 0.1.
"""

from sctmot.detections.perturb import (
    PERTURB_PRESETS,
    PerturbConfig,
    expected_stats,
    perturb_detections,
    perturb_with_sources,
    resolve_perturb_config,
)
from sctmot.eval.forecast import ForecastResult, ForecastStats, evaluate_forecast
from sctmot.eval.mot_metrics import (
    METRIC_KEYS,
    EvalWarning,
    MissingResultWarning,
    UnmatchedResultWarning,
    evaluate_mot,
    evaluate_tables,
    load_eval_inputs,
)

__all__ = [
    "METRIC_KEYS",
    "PERTURB_PRESETS",
    "EvalWarning",
    "ForecastResult",
    "ForecastStats",
    "MissingResultWarning",
    "PerturbConfig",
    "UnmatchedResultWarning",
    "evaluate_forecast",
    "evaluate_mot",
    "evaluate_tables",
    "expected_stats",
    "load_eval_inputs",
    "perturb_detections",
    "perturb_with_sources",
    "resolve_perturb_config",
]
