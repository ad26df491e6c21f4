"""The one timer of every speed figure: a :class:`Stopwatch` that accumulates, :func:`median_time`, and
:func:`busy_load` for the loaded half of a quiet/loaded pair.

Speed figures on a shared machine are ratios against a baseline timed in the same run; the median of repeats
(:func:`median_time`) resists other jobs' bursts. A :class:`Stopwatch` adds up the time spent in the code run
under it (a tracker's ``update`` calls, a render stage), on wall time (``time.perf_counter``) or on the
process's CPU time (``time.process_time``: frames per second per core, unaffected by other processes).

Example:
    >>> sw = Stopwatch()
    >>> for _ in range(3):
    ...     with sw:
    ...         _ = sum(range(1000))
    >>> sw.count, sw.seconds > 0
    (3, True)
    >>> median_time(lambda: sum(range(1000)), repeats=5) > 0
    True
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import time
from collections.abc import Callable, Iterator
from typing import Any

__all__ = ["Stopwatch", "busy_load", "median_time"]


class Stopwatch:
    """Accumulated seconds and number of timed blocks (``with sw: ...``).

    Args:
        clock: ``time.perf_counter`` (wall time, default) or ``time.process_time`` (this process's CPU time).
    """

    def __init__(self, clock: Callable[[], float] = time.perf_counter) -> None:
        self.clock = clock
        self.seconds = 0.0
        self.count = 0
        self._start = 0.0

    def __enter__(self) -> Stopwatch:
        self._start = self.clock()
        return self

    def __exit__(self, *exc: object) -> None:
        self.seconds += self.clock() - self._start
        self.count += 1


def median_time(fn: Callable[[], Any], repeats: int, warmup: int = 0, sync: Callable[[], Any] | None = None) -> float:
    """Median seconds of ``repeats`` calls of ``fn`` after ``warmup`` untimed ones (``sync`` after each, e.g.
    ``torch.cuda.synchronize``, so asynchronous work is inside the time)."""
    sync = sync or (lambda: None)
    for _ in range(warmup):
        fn()
    sync()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        sync()
        times.append(time.perf_counter() - t)
    times.sort()
    return times[len(times) // 2]


def _burn() -> None:
    x = 0
    while True:
        x = (x * 1103515245 + 12345) % 2**31


@contextlib.contextmanager
def busy_load(processes: int, settle: float = 0.5) -> Iterator[None]:
    """Run the block beside ``processes`` busy-looping processes (each keeps one core busy, as another user's job
    would), started ``settle`` seconds before it and terminated after it; ``0``: a quiet run."""
    procs = [mp.Process(target=_burn, daemon=True) for _ in range(processes)]
    try:
        for p in procs:
            p.start()
        if procs:
            time.sleep(settle)
        yield
    finally:
        for p in procs:
            if p.pid is not None:
                p.terminate()
                p.join()
