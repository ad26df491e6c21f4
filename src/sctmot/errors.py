"""Error types that the CLI turns into one clear line instead of a traceback."""

from __future__ import annotations

from pathlib import Path


class SctmotError(Exception):
    """Base class of every error a user can cause (bad file, bad flag, missing data)."""


class InputFileError(SctmotError):
    """A malformed input file, with the file and (when known) the 1-based line.

    Example:
        >>> str(InputFileError("gt.txt", 3, "w must be > 0, got -1"))
        'gt.txt:3: w must be > 0, got -1'
    """

    def __init__(self, path: str | Path, line: int | None, message: str) -> None:
        self.path = str(path)
        self.line = line
        self.message = message
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")


class CorruptImageError(SctmotError):
    """An image file that exists but cannot be decoded (corrupt, truncated or not an image)."""


class CorruptFrameWarning(UserWarning):
    """A frame of an image sequence that could not be decoded and was skipped."""
