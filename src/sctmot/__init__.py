"""SCT-MOT: air-to-air multi-UAV swarm tracking.

Public API (import from ``sctmot``)::

    from sctmot import Pipeline, SCTTracker, TrackerConfig            # the image pipeline, the tracker
    from sctmot import MotTable, Sequence, discover_sequences, read_gt, write_results

The MOTChallenge I/O is imported with the package; the pipeline, the tracker and the model loaders (which import
torch) when first named.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from sctmot.errors import InputFileError, SctmotError
from sctmot.io import (
    MotTable,
    SeqInfo,
    Sequence,
    discover_sequences,
    read_det,
    read_gt,
    read_results,
    read_seqinfo,
    write_det,
    write_gt,
    write_results,
    write_seqinfo,
)
from sctmot.registry import Registry

if TYPE_CHECKING:
    from sctmot.detections import perturb_detections
    from sctmot.eval import evaluate_mot
    from sctmot.models.appearance import load_appearance
    from sctmot.models.detector import load_detector
    from sctmot.motion import build_predictor
    from sctmot.pipeline import Pipeline, PipelineConfig, load_pipeline_config
    from sctmot.sim import simulate_dataset
    from sctmot.tracking import SCTTracker, TrackerConfig

__version__ = "0.1.0"

#: Names imported on first use (PEP 562), by the module that defines them.
_LAZY = {
    "Pipeline": "sctmot.pipeline",
    "PipelineConfig": "sctmot.pipeline",
    "load_pipeline_config": "sctmot.pipeline",
    "SCTTracker": "sctmot.tracking",
    "TrackerConfig": "sctmot.tracking",
    "build_predictor": "sctmot.motion",
    "load_detector": "sctmot.models.detector",
    "load_appearance": "sctmot.models.appearance",
    "evaluate_mot": "sctmot.eval",
    "perturb_detections": "sctmot.detections",
    "simulate_dataset": "sctmot.sim",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'sctmot' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)


__all__ = [
    "InputFileError",
    "MotTable",
    "Pipeline",
    "PipelineConfig",
    "Registry",
    "SCTTracker",
    "SctmotError",
    "SeqInfo",
    "Sequence",
    "TrackerConfig",
    "build_predictor",
    "discover_sequences",
    "evaluate_mot",
    "load_appearance",
    "load_detector",
    "load_pipeline_config",
    "perturb_detections",
    "read_det",
    "read_gt",
    "read_results",
    "read_seqinfo",
    "simulate_dataset",
    "write_det",
    "write_gt",
    "write_results",
    "write_seqinfo",
]
