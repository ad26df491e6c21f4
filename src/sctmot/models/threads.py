"""Torch intra-op threads for small per-frame models (the tracker's SMTP, the appearance branch).

A swarm is a small batch: with torch's default pool (one thread per core) such a model slows several-fold as soon as
anything else runs on the machine (BENCHMARKS.md, "Thread policy"). :func:`intra_op_threads` runs a block with a
given thread count and restores the process's setting after.

Example:
    >>> import torch
    >>> before = torch.get_num_threads()
    >>> with intra_op_threads(1):
    ...     torch.get_num_threads()
    1
    >>> torch.get_num_threads() == before
    True
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch


@contextmanager
def intra_op_threads(n: int) -> Iterator[None]:
    """Run the block with ``n`` torch intra-op threads (``0``: leave the process's setting)."""
    outer = torch.get_num_threads()
    change = bool(n) and n != outer
    if change:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        if change:
            torch.set_num_threads(outer)
