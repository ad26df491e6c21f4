"""Public detections for back-end comparisons: seeded perturbed ground truth (``sctmot perturb``)."""

from sctmot.detections.perturb import (
    PERTURB_PRESETS,
    PerturbConfig,
    expected_stats,
    perturb_detections,
    perturb_with_sources,
    resolve_perturb_config,
)

__all__ = [
    "PERTURB_PRESETS",
    "PerturbConfig",
    "expected_stats",
    "perturb_detections",
    "perturb_with_sources",
    "resolve_perturb_config",
]
