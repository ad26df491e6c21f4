"""Reading a user's text input file (layer 0: the config loader and the MOT readers both use it).

Example:
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
    >>> _ = p.write_bytes(b"\\xef\\xbb\\xbfok\\n")
    >>> read_text_file(p)
    'ok\\n'
"""

from __future__ import annotations

import codecs
from pathlib import Path

from sctmot.errors import InputFileError

__all__ = ["read_text_file"]


def read_text_file(path: str | Path) -> str:
    """The text of an input file read as UTF-8 (a byte-order mark is dropped); anything else is one clear error.

    Raises:
        InputFileError: the file cannot be read, or is not UTF-8 text (naming the line of the first bad byte).

    Example:
        >>> import tempfile, pathlib
        >>> p = pathlib.Path(tempfile.mkdtemp()) / "seqinfo.ini"
        >>> _ = p.write_bytes(b"\\xef\\xbb\\xbf[Sequence]\\nname=caf\\xe9\\n")
        >>> read_text_file(p)
        Traceback (most recent call last):
        ...
        sctmot.errors.InputFileError: ...seqinfo.ini:2: not UTF-8 text (byte 0xe9 at offset 22); save it as UTF-8
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputFileError(path, None, f"cannot read ({exc.strerror or exc})") from None
    bom = len(codecs.BOM_UTF8) if data.startswith(codecs.BOM_UTF8) else 0
    try:
        return data[bom:].decode("utf-8")
    except UnicodeDecodeError as exc:
        exc.start += bom
        line = data.count(b"\n", 0, exc.start) + 1
        byte = data[exc.start : exc.start + 1].hex()
        msg = f"not UTF-8 text (byte 0x{byte} at offset {exc.start}); save it as UTF-8"
        raise InputFileError(path, line, msg) from None
