"""Every score: tracking metrics (TrackEval), forecast ADE/FDE and detector AP/recall.

- :mod:`sctmot.eval.mot_metrics`: HOTA, DetA, AssA, MOTA, IDF1, IDSW, FP, FN (``sctmot eval``);
- :mod:`sctmot.eval.switches`: each identity switch of the IDSW count, and what kind (``sctmot eval --switches``);
- :mod:`sctmot.eval.forecast`: ADE/FDE of motion predictors on ground-truth windows (``sctmot forecast``);
- :mod:`sctmot.eval.detection`: AP50, AP50:95 and recall per size bin of the detector (``sctmot eval-detector``;
  imported on its own, it needs torch).

The perturbed-ground-truth detections live in :mod:`sctmot.detections`; ``perturb_detections`` is re-exported
here for code written against sctmot 0.1.
"""

from sctmot.detections.perturb import perturb_detections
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
from sctmot.eval.switches import IdentitySwitch, clear_switches

__all__ = [
    "METRIC_KEYS",
    "EvalWarning",
    "ForecastResult",
    "ForecastStats",
    "IdentitySwitch",
    "MissingResultWarning",
    "UnmatchedResultWarning",
    "clear_switches",
    "evaluate_forecast",
    "evaluate_mot",
    "evaluate_tables",
    "load_eval_inputs",
    "perturb_detections",
]
