"""The SCT-MOT online tracker (paper Sec. III-E): tracklets, M_S/M_A/M_F similarities, association.

Example:
    >>> import numpy as np
    >>> from sctmot.tracking import SCTTracker, TrackerConfig
    >>> trk = SCTTracker(TrackerConfig(predictor="cv"), image_size=(640, 480))
    >>> trk.update(np.array([[10.0, 10, 20, 20, 0.9]]))[:, 4].tolist()
    [1.0]
"""

from sctmot.tracking.base import TRACKERS, Tracker
from sctmot.tracking.tracker import SCTTracker, TrackerConfig, TrackMotion, shared_predictor

__all__ = ["TRACKERS", "SCTTracker", "TrackMotion", "Tracker", "TrackerConfig", "shared_predictor"]
