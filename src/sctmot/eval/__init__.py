"""Evaluation: TrackEval tracking metrics and perturbed-ground-truth detections."""

from sctmot.eval.mot_metrics import METRIC_KEYS, MissingResultWarning, evaluate_mot, evaluate_tables

__all__ = ["METRIC_KEYS", "MissingResultWarning", "evaluate_mot", "evaluate_tables"]
