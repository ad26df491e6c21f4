"""Files written whole or not at all: write beside the final name, then rename into place.

A run killed mid-write (Ctrl-C, out of memory, a lost machine) leaves the previous file, or none, never half of
one; ``os.replace`` is atomic on one filesystem. The file gets the permissions a plain ``open()`` would give it
(``0o666`` less the process's umask), whatever the writer chose: safetensors creates its files owner-only
(``0o600``), which would lock other users out of shared weights and results. A symbolic link at ``path`` is
replaced by the file, never written through (a results link pointing at a gt file must not overwrite the gt), and
a path that is no regular file (``/dev/null``, a FIFO) is written into, not renamed over: a rename would put a
plain file in place of the device.

Example:
    >>> import tempfile
    >>> from pathlib import Path
    >>> out = Path(tempfile.mkdtemp()) / "report.txt"
    >>> with atomic_path(out) as tmp:
    ...     _ = tmp.write_text("done")
    >>> out.read_text(), sorted(p.name for p in out.parent.iterdir())
    ('done', ['report.txt'])
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = ["atomic_path", "unlink_link"]


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` (parent folders created) for the block to write; renamed to ``path`` when
    the block ends without an error, removed in every case."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    special = path.exists() and not path.is_file() and not path.is_symlink()
    tmp = (Path(tempfile.gettempdir()) if special else path.parent) / f".{path.name}.{os.getpid()}.tmp"
    try:
        yield tmp
        if special:
            with tmp.open("rb") as src, path.open("wb") as dst:
                shutil.copyfileobj(src, dst)
        else:
            os.chmod(tmp, 0o666 & ~_umask())
            os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def unlink_link(path: Path) -> None:
    """Remove ``path`` when it is a symbolic link, before a writer that opens it in place (results written frame
    by frame, a video): the file then replaces the link, as :func:`atomic_path`'s rename does, and the link's
    target, outside the output folder, is left alone."""
    if path.is_symlink():
        path.unlink()


def _umask() -> int:
    """The process's umask: from ``/proc/self/status`` on Linux, else read by setting the strictest mask and
    putting the old one back (Python has no getter; meanwhile another thread's new file is at most stricter)."""
    with contextlib.suppress(OSError, ValueError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    mask = os.umask(0o077)
    os.umask(mask)
    return mask
