"""Motion predictors (constant velocity, Kalman, EqMotion, SMTP) behind one interface."""

from sctmot.motion import cv, kalman, learned  # noqa: F401  (register cv, cv-last, kalman, smtp, eqmotion)
from sctmot.motion.base import PREDICTORS, MotionPredictor, build_predictor

__all__ = ["PREDICTORS", "MotionPredictor", "build_predictor"]
