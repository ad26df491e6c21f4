"""The CPU thread policy of every sctmot model: many threads only where the work is large, and no busy-waiting.

Measured on the 2-core development machine with one other process on the second core (BENCHMARKS.md, "The
detector's thread policy"): a thread pool that spin-waits between parallel regions (OpenMP's default in torch,
onnxruntime's default) loses its second core to the other process and runs 2-3x slower than on a quiet machine,
while a pool that sleeps while it waits keeps the quiet speed within 1.5x. Hence:

* the tracker's small per-frame models (SMTP, EqMotion, the appearance branch) run on **one** intra-op thread
  (:func:`sctmot.models.threads.intra_op_threads`): a swarm is a small batch, a second thread gains little;
* the detector runs on the process's threads (one per core) in a **passive** pool: the command line sets
  ``OMP_WAIT_POLICY=PASSIVE`` before torch starts (:func:`passive_openmp`; a value you set yourself is kept), and
  onnxruntime sessions are made with spinning off (:func:`ort_session_options`);
* ``sctmot track --workers N`` gives each worker process one thread (:mod:`sctmot.parallel`).

Example:
    >>> opts = ort_session_options(1)
    >>> opts.intra_op_num_threads
    1
"""

from __future__ import annotations

import os
import sys
from typing import Any

#: OpenMP's waiting policy for torch's CPU pool; read once, when torch's OpenMP runtime starts.
OMP_POLICY = "PASSIVE"


def passive_openmp() -> str | None:
    """Ask torch's OpenMP pool to sleep, not spin, while it waits (``OMP_WAIT_POLICY=PASSIVE``) unless the variable
    is already set; returns the policy in effect (``None``: torch already started with OpenMP's default, too late
    to change). Call it before torch is imported (the ``sctmot`` command does, first thing)."""
    if "OMP_WAIT_POLICY" not in os.environ and "torch" not in sys.modules:
        os.environ["OMP_WAIT_POLICY"] = OMP_POLICY
    return os.environ.get("OMP_WAIT_POLICY")


def ort_session_options(threads: int = 1) -> Any:
    """onnxruntime ``SessionOptions`` of this policy: ``threads`` intra-op threads (0: onnxruntime's default, one per
    core), one inter-op thread, spinning off, errors-only logging. Needs onnxruntime (the ``export`` extra)."""
    import onnxruntime as ort

    opts = ort.SessionOptions()
    if threads:
        opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.add_session_config_entry("session.intra_op.allow_spinning", "0")
    opts.add_session_config_entry("session.inter_op.allow_spinning", "0")
    opts.log_severity_level = 3  # errors only: not its notes on fp16 nodes it cannot constant-fold
    return opts
