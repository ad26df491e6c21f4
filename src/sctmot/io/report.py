"""What every verb prints and writes: aligned tables and JSON reports.

:func:`format_table` lays out rows of dicts by a list of :class:`Column` specs (plain fixed-width text or a
Markdown pipe table); :func:`write_json` writes a report with undefined figures (NaN, inf) as ``null``, since
JSON has no NaN and a strict reader rejects it.

Example:
    >>> cols = [Column("name", "tracker", 8, "", "<"), Column("HOTA", width=7), Column("IDSW", width=6, fmt="d")]
    >>> rows = [{"name": "sctmot", "HOTA": 71.234, "IDSW": 12}, {"name": "cv", "HOTA": None, "IDSW": 40}]
    >>> print(format_table(rows, cols))
    tracker    HOTA  IDSW
    sctmot    71.23    12
    cv            -    40
    >>> print(format_table(rows[:1], cols, markdown=True))
    | tracker | HOTA | IDSW |
    |---|---|---|
    | sctmot | 71.23 | 12 |
"""

from __future__ import annotations

import json
import math
import tempfile
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "Column",
    "check_not_an_input",
    "check_output_dir",
    "check_output_file",
    "check_outside",
    "format_table",
    "json_safe",
    "resolved_inputs",
    "write_json",
]


@dataclass(frozen=True)
class Column:
    """One table column.

    Attributes:
        key: the row field shown (rows are mappings).
        title: the header (default: ``key``).
        width: the plain layout's field width (header and cells).
        fmt: a format spec (``".2f"``, ``"d"``; ``""`` for text), or a callable returning the cell text.
        align: ``">"`` (numbers) or ``"<"``.
    """

    key: str
    title: str | None = None
    width: int = 8
    fmt: str | Callable[[Any], str] = ".2f"
    align: str = ">"

    def cell(self, row: Mapping[str, Any]) -> str:
        value = row.get(self.key)
        if callable(self.fmt):
            return self.fmt(value)
        if value is None:
            return "-"
        return format(value, self.fmt)


def format_table(rows: Iterable[Mapping[str, Any]], columns: list[Column], markdown: bool = False) -> str:
    """Rows as aligned text, one line per row after a header line (or a Markdown pipe table)."""
    rows = list(rows)
    titles = [c.title if c.title is not None else c.key for c in columns]
    if markdown:
        lines = ["| " + " | ".join(titles) + " |", "|" + "|".join("---" for _ in columns) + "|"]
        lines += ["| " + " | ".join(c.cell(r) for c in columns) + " |" for r in rows]
        return "\n".join(lines)
    lines = ["".join(f"{t:{c.align}{c.width}}" for t, c in zip(titles, columns, strict=True))]
    lines += ["".join(f"{c.cell(r):{c.align}{c.width}}" for c in columns) for r in rows]
    return "\n".join(lines)


def json_safe(x: Any) -> Any:
    """``x`` with every non-finite float replaced by ``None`` (recursively through dicts, lists and tuples)."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, Mapping):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    return x


def write_json(path: str | Path, doc: Any) -> Path:
    """Write ``doc`` as indented JSON (parent folders created, undefined figures ``null``); returns the path."""
    from sctmot.io.atomic import atomic_path

    path = Path(path)
    with atomic_path(path) as tmp:  # a kill never leaves half a report
        tmp.write_text(json.dumps(json_safe(doc), indent=2) + "\n")
    return path


def check_output_dir(path: str | Path, flag: str = "--out", create: bool = True) -> Path:
    """Create the output folder ``path`` (and its parents) and check it can be written, before any work.

    With ``create=False`` nothing is created: the folder, or the nearest existing folder above it, must be
    writable (for a verb that validates its inputs first and creates the folder only once it writes).

    Raises:
        SctmotError: ``path`` is a file, cannot be created, or is not writable (one line naming the option).
    """
    import os

    from sctmot.errors import SctmotError

    path = Path(path)
    if path.exists() and not path.is_dir():
        raise SctmotError(f"{flag} {path}: exists and is not a folder")
    if not create:
        _check_nearest_folder(path, flag)
        return path
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SctmotError(f"{flag} {path}: cannot create the folder ({exc.strerror or exc})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise SctmotError(f"{flag} {path}: the folder is not writable")
    _takes_files(path, flag, path)
    return path


def check_output_file(path: str | Path, flag: str = "--json") -> Path:
    """Check, before any work, that the file ``path`` can be written (nothing is created or changed, but for a
    nameless temporary file in the nearest existing folder, gone when closed).

    The nearest existing folder above it must be a writable folder, and ``path`` itself must not be a folder (nor
    a read-only file).

    Raises:
        SctmotError: ``path`` is a folder, a file stands where one of its folders goes, or the place is not
            writable (one line naming the option).

    Example:
        >>> import tempfile
        >>> d = Path(tempfile.mkdtemp())
        >>> check_output_file(d / "new" / "scores.json").name
        'scores.json'
        >>> check_output_file(d)
        Traceback (most recent call last):
        ...
        sctmot.errors.SctmotError: --json ...: is a folder, not a file
    """
    import os

    from sctmot.errors import SctmotError

    path = Path(path)
    if path.is_dir():
        raise SctmotError(f"{flag} {path}: is a folder, not a file")
    if path.exists() and not os.access(path, os.W_OK):
        raise SctmotError(f"{flag} {path}: the file is not writable")
    _check_nearest_folder(path.parent, flag, path)
    return path


def _check_nearest_folder(folder: Path, flag: str, path: Path | None = None) -> None:
    """``folder``, or the nearest existing folder above it, must be a writable folder (``path``: named in errors)."""
    import os

    from sctmot.errors import SctmotError

    path = path or folder
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise SctmotError(f"{flag} {path}: {folder} is a file, not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise SctmotError(f"{flag} {path}: the folder {folder} is not writable")
    _takes_files(folder, flag, path)


def _takes_files(folder: Path, flag: str, path: Path) -> None:
    """One error when ``folder`` takes no new file: ``os.access`` says yes to root everywhere, and to /proc or a
    read-only mount. A nameless temporary file (``O_TMPFILE``; a named one, deleted at once, where the file
    system has none) tells."""
    from sctmot.errors import SctmotError

    try:
        tempfile.TemporaryFile(dir=folder).close()
    except OSError as exc:
        raise SctmotError(f"{flag} {path}: the folder {folder} takes no files ({exc.strerror or exc})") from None


def check_outside(path: str | Path, seqs: Iterable[Any], flag: str) -> None:
    """One :class:`SctmotError` when the output file ``path`` lies inside one of the input sequences ``seqs``
    (MOTChallenge folders): it would replace their gt, seqinfo or a frame."""
    from sctmot.errors import SctmotError

    where = Path(path).resolve().parents
    for seq in seqs:
        if seq.path.resolve() in where:
            raise SctmotError(f"{flag} {path}: is inside the input sequence {seq.path}; write it elsewhere")


def resolved_inputs(files: Iterable[Any]) -> frozenset[Path]:
    """The resolved paths of the existing ``files`` (``None`` and missing ones skipped): what
    :func:`check_not_an_input` compares outputs with, computed once for a run with many outputs."""
    return frozenset(Path(f).resolve() for f in files if f is not None and Path(f).is_file())


def check_not_an_input(path: str | Path | None, flag: str, files: Iterable[Any] = (), seqs: Iterable[Any] = ()) -> None:
    """One :class:`SctmotError` when the output ``path`` is one of the run's input ``files`` (a config, weights,
    detection files; missing ones and ``None`` are skipped; a frozenset is taken as :func:`resolved_inputs`) or
    lies inside one of its input sequences ``seqs``."""
    from sctmot.errors import SctmotError

    if path is None:
        return
    inputs = files if isinstance(files, frozenset) else resolved_inputs(files)
    if Path(path).resolve() in inputs:
        raise SctmotError(f"{flag} {path}: is one of this run's inputs; write it elsewhere")
    check_outside(Path(path), seqs, flag)
