"""Input/output: MOTChallenge files and sequences, frame sources."""

from sctmot.io.mot import (
    MotTable,
    SeqInfo,
    Sequence,
    discover_sequences,
    iter_frames_with_rows,
    read_det,
    read_gt,
    read_results,
    read_seqinfo,
    read_sequence_detections,
    write_det,
    write_gt,
    write_results,
    write_seqinfo,
)

__all__ = [
    "MotTable",
    "SeqInfo",
    "Sequence",
    "discover_sequences",
    "iter_frames_with_rows",
    "read_det",
    "read_gt",
    "read_results",
    "read_seqinfo",
    "read_sequence_detections",
    "write_det",
    "write_gt",
    "write_results",
    "write_seqinfo",
]
