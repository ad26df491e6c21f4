"""Motion predictors (constant velocity, Kalman, EqMotion, SMTP) behind one interface and registry.

``PREDICTORS`` fills itself on first use from :mod:`sctmot.motion.cv`, :mod:`sctmot.motion.kalman` and
:mod:`sctmot.motion.learned`, so importing this package stays light and models can use
:mod:`sctmot.motion.geometry` without an import cycle.
"""

from sctmot.motion.base import PREDICTORS, MotionPredictor, build_predictor

__all__ = ["PREDICTORS", "MotionPredictor", "build_predictor"]
