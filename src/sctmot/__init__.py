"""SCT-MOT: air-to-air multi-UAV swarm tracking.

Public API (import from ``sctmot``)::

    from sctmot import MotTable, Sequence, discover_sequences, read_gt, write_results
"""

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

__version__ = "0.1.0"

__all__ = [
    "InputFileError",
    "MotTable",
    "Registry",
    "SctmotError",
    "SeqInfo",
    "Sequence",
    "discover_sequences",
    "read_det",
    "read_gt",
    "read_results",
    "read_seqinfo",
    "write_det",
    "write_gt",
    "write_results",
    "write_seqinfo",
]
