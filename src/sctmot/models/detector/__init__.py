"""YOLOX-style detector of paper Sec. III-D (CSPDarknet + PAFPN + fusion hook + decoupled head).

Example:
    >>> from sctmot.models.detector import Detector, DetectorConfig
    >>> Detector(DetectorConfig.preset("nano")).cfg.input_size
    (640, 384)
"""

from sctmot.models.detector.head import HeadOutput
from sctmot.models.detector.model import Detector, DetectorConfig
from sctmot.models.detector.postprocess import Detections, Letterbox
from sctmot.models.detector.weights import load_detector, save_detector

__all__ = ["Detections", "Detector", "DetectorConfig", "HeadOutput", "Letterbox", "load_detector", "save_detector"]
