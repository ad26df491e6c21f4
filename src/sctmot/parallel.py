"""Many sources at once: ``sctmot track --workers N`` (a local process pool) and ``--engine ray`` (Ray tasks).

The unit of work is one source (a video, an image folder, one MOT sequence): :func:`track_job` tracks it exactly
as the in-process :func:`~sctmot.pipeline.run_track` does (its own tracker, ids from 1, ``OUT/<name>.txt`` written
frame by frame), so the files are those of one worker on as many torch threads, byte for byte (another thread
count rounds torch's oneDNN convolutions differently, which can move a written box by 0.01 px).
:func:`~sctmot.pipeline.run_track` checks every input in the parent before a worker starts; here only the
tracking is distributed:

- :func:`run_pool`: a :class:`concurrent.futures.ProcessPoolExecutor` whose processes are forked from a fork
  server (``forkserver``; ``spawn`` where there is none; never ``fork`` from the parent: torch and ``fork`` do
  not mix). The server imports torch and the models once, while the parent is still checking the inputs
  (:func:`warm_up`), so a worker starts in a fraction of a second. Each worker pins torch, OpenMP and OpenCV to
  the config's ``threads`` (1 unless ``--threads`` says otherwise) and builds its
  :class:`~sctmot.pipeline.Pipeline` once, on its first source.
- :func:`run_ray`: one Ray task per source (the ``ray`` extra), on a running cluster (``address``) or on a local
  instance of ``workers`` CPUs. On several machines the inputs and ``OUT`` must be on a filesystem every node
  sees at the same path, and sctmot installed on every node.

A source that fails (an exception while it is tracked, a worker process that dies) is one
:class:`SourceResult` with ``error`` set; the others go on. Its results file holds the frames done before the
failure.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sctmot.errors import SctmotError

__all__ = [
    "ENGINES",
    "SourceJob",
    "SourceResult",
    "WorkerSetup",
    "require_ray",
    "run_pool",
    "run_ray",
    "track_all",
    "track_job",
]

#: ``sctmot track --engine``: ``local`` (this machine: in-process or a process pool) or ``ray``.
ENGINES = ("local", "ray")
RAY_INSTALL = "pip install 'sctmot[ray]'"


@dataclass
class SourceJob:
    """One source to track: live (``source``, a :class:`~sctmot.io.frames.FrameSource`) or on its detections
    (``sequence``, a :class:`~sctmot.io.mot.Sequence`, and its ``detections`` table, already read and checked)."""

    name: str
    source: Any = None
    sequence: Any = None
    detections: Any = None

    @property
    def frames(self) -> int:
        """Frames expected (a video's container count, a sequence's ``seqLength``; 0: unknown)."""
        return len(self.source) if self.source is not None else int(self.sequence.info.seq_length)


@dataclass
class SourceResult:
    """What became of one :class:`SourceJob`: its :class:`~sctmot.pipeline.TrackSummary` (live), the frames tracked,
    or ``error`` (one line) when it failed."""

    name: str
    summary: Any = None
    frames: int = 0
    error: str | None = None


@dataclass(frozen=True)
class WorkerSetup:
    """What every worker needs besides its source: the pipeline config (``threads`` >= 1: the worker's torch,
    OpenMP and OpenCV threads), the output folder and whether to write the annotated video."""

    config: Any
    out_dir: Path
    save_video: bool = False


_STATE: dict[str, Any] = {}  # per worker process: the setup it was built for, its pipeline and public tracker
# this process is a pool worker (init_worker ran); it got Ctrl-C (then it tracks no further source)
_WORKER = {"pool": False, "interrupted": False}


def require_ray() -> Any:
    """The ``ray`` module, or an :class:`SctmotError` naming the extra to install."""
    try:
        import ray
    except ImportError:
        raise SctmotError(f"--engine ray needs Ray, which is not installed: {RAY_INSTALL}") from None
    return ray


def pin_threads(threads: int) -> None:
    """Give this process ``threads`` CPU threads: ``OMP_NUM_THREADS``/``MKL_NUM_THREADS`` (read when torch is
    first imported, so set before), torch's intra-op pool and OpenCV's."""
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = str(threads)
    import cv2
    import torch

    torch.set_num_threads(threads)
    cv2.setNumThreads(threads)


def init_worker(setup: WorkerSetup) -> None:
    """Process-pool initializer: threads pinned before the first source; the worker exits when its parent does."""
    import threading

    signal.signal(signal.SIGINT, signal.default_int_handler)  # Ctrl-C stops the source (the fork server ignores it)
    threading.Thread(target=_exit_with_parent, daemon=True).start()
    _WORKER["pool"] = True
    _prepare(setup)


def _exit_with_parent() -> None:
    """Leave the moment the process that started the pool is gone (a killed ``sctmot track``) rather than track
    the rest of a source nobody waits for (``multiprocessing.parent_process()``: that process, not the fork
    server; its sentinel becomes ready when it exits)."""
    import multiprocessing

    parent = multiprocessing.parent_process()
    if parent is not None:
        parent.join()
        os._exit(1)


def _prepare(setup: WorkerSetup) -> dict[str, Any]:
    """This process's state for ``setup`` (threads pinned, warnings on one line), made once per process."""
    if _STATE.get("setup") != setup:
        import warnings

        pin_threads(worker_threads(setup.config.threads))
        warnings.formatwarning = _one_line_warning
        _STATE.clear()
        _STATE["setup"] = setup
    return _STATE


def _one_line_warning(message, category, filename, lineno, line=None) -> str:
    return f"warning: {message}\n"


def _pipeline(setup: WorkerSetup) -> Any:
    """The worker's pipeline, built on its first live source and reused (``track_source`` resets it per source)."""
    state = _prepare(setup)
    if "pipe" not in state:
        from sctmot.pipeline import Pipeline

        state["pipe"] = Pipeline(setup.config, appearance=_branch(setup))
    return state["pipe"]


def _branch(setup: WorkerSetup) -> Any:
    """The appearance branch, as :func:`~sctmot.pipeline.run_track` loads it (its ONNX export with onnxruntime)."""
    state = _prepare(setup)
    if "branch" not in state:
        from sctmot.export import runtime
        from sctmot.pipeline import load_branch

        cfg = setup.config
        onnx = runtime.uses_onnx(cfg.backend)
        state["branch"] = runtime.onnx_appearance(cfg.appearance) if onnx else load_branch(cfg.appearance)
    return state["branch"]


def _public(setup: WorkerSetup) -> tuple[Any, Any, Any]:
    """The tracker config, appearance branch and predictor for tracking a sequence on its detections."""
    state = _prepare(setup)
    if "public" not in state:
        from sctmot.export import runtime
        from sctmot.pipeline import tracker_config

        cfg, branch = setup.config, _branch(setup)
        tracker_cfg = tracker_config(cfg.tracker, branch)
        predictor = runtime.onnx_predictor(tracker_cfg) if runtime.uses_onnx(cfg.backend) else None
        state["public"] = (tracker_cfg, branch, predictor)
    return state["public"]


def track_job(setup: WorkerSetup, job: SourceJob) -> SourceResult:
    """Track one source in this process and write its files; an exception becomes the result's ``error``."""
    if _WORKER["interrupted"]:  # a source queued to this worker before the Ctrl-C: returned at once, the pool can close
        return SourceResult(job.name, error="interrupted")
    try:
        if job.source is not None:
            from sctmot.pipeline import track_source

            s = track_source(_pipeline(setup), job.source, job.name, setup.out_dir, setup.save_video, progress=False)
            return SourceResult(job.name, s, s.frames)
        from sctmot.tracking.sequence import track_sequences

        tracker_cfg, branch, predictor = _public(setup)
        seq = job.sequence
        n = track_sequences([seq], {seq.name: job.detections}, tracker_cfg, setup.out_dir, False, setup.config.cmc,
                            branch, predictor)  # fmt: skip
        return SourceResult(job.name, frames=n)
    except Exception as exc:  # one source's failure, whatever it is, must not stop the others
        return SourceResult(job.name, error=one_line(exc))
    except KeyboardInterrupt:  # Ctrl-C: the source's files are closed; a pool worker takes no other source
        if not _WORKER["pool"]:
            raise
        _WORKER["interrupted"] = True
        return SourceResult(job.name, error="interrupted")


def one_line(exc: BaseException) -> str:
    """``exc`` as one line: a user's error as it reads, a file error with its file, anything else with its type
    and where it was raised."""
    if isinstance(exc, SctmotError):
        text = str(exc)
    elif isinstance(exc, OSError) and exc.strerror:
        text = f"{exc.filename}: {exc.strerror}" if exc.filename else exc.strerror
    else:
        text = f"{type(exc).__name__}: {exc}"
        tb = exc.__traceback__
        while tb is not None and tb.tb_next is not None:
            tb = tb.tb_next
        if tb is not None:
            text += f" ({Path(tb.tb_frame.f_code.co_filename).name}:{tb.tb_lineno})"
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    return lines[0] if lines else type(exc).__name__


def track_all(
    jobs: list[SourceJob],
    setup: WorkerSetup,
    workers: int,
    engine: str = "local",
    address: str | None = None,
    progress: bool = True,
) -> list[SourceResult]:
    """Track every job on ``engine`` (``local``: :func:`run_pool`, ``ray``: :func:`run_ray`) behind one progress
    bar over the frames, advanced by each source's frames as it finishes (a failed source's leave the total);
    results in the order of ``jobs``."""
    from tqdm import tqdm

    total = sum(j.frames for j in jobs)
    failed = 0
    with tqdm(total=total or None, desc="track", unit="frame", disable=not progress) as bar:

        def done(job: SourceJob, res: SourceResult) -> None:
            nonlocal failed
            if res.error is None:
                bar.update(job.frames)
            else:  # its frames are not done: the bar's total drops, so it ends at the frames tracked
                failed += 1
                if bar.total:
                    bar.total = max(bar.total - job.frames, bar.n)
                    bar.refresh()
            bar.set_postfix_str(job.name + (f", {failed} failed" if failed else ""))

        if engine == "ray":
            return run_ray(jobs, setup, workers, address, done)
        return run_pool(jobs, setup, workers, done)


#: What a worker imports, loaded once by the fork server before any worker is forked from it (a name that is not
#: there is skipped).
PRELOAD = (
    "torch",
    "torchvision",
    "cv2",
    "sctmot.detectors",
    "sctmot.models.detector",
    "sctmot.models.appearance",
    "sctmot.motion.learned",
    "sctmot.tracking.sequence",
    "sctmot.pipeline",
)


def pool_context() -> Any:
    """The pool's start method: ``forkserver`` where there is one (Linux, macOS), else ``spawn``; never ``fork``
    from this process, whose torch may hold threads."""
    import multiprocessing

    method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
    return multiprocessing.get_context(method)


def warm_up(threads: int) -> None:
    """Start the fork server now: it imports :data:`PRELOAD` (torch with ``OMP_NUM_THREADS``/``MKL_NUM_THREADS``
    = ``threads`` in its environment, before torch loads; it runs no torch op, so it holds no thread to fork)
    while this process checks the inputs, and each worker starts as a fork of it without importing them again.
    It forks nothing until a job is submitted; one server serves the process's later pools. No-op with
    ``spawn``."""
    ctx = pool_context()
    if ctx.get_start_method() != "forkserver":
        return
    from multiprocessing import forkserver

    ctx.set_forkserver_preload(list(PRELOAD))
    saved = {v: os.environ.get(v) for v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    os.environ.update(dict.fromkeys(saved, str(threads)))
    sigint = _ignore_sigint()  # a Ctrl-C while the server imports is ours to report, not a traceback of its
    try:
        forkserver.ensure_running()  # launches the server (if none) and returns: its imports go on beside us
    finally:
        if sigint is not None:
            signal.signal(signal.SIGINT, sigint)
        for var, value in saved.items():
            if value is None:
                os.environ.pop(var, None)
            else:
                os.environ[var] = value


def _ignore_sigint() -> Any:
    """Ignore SIGINT (inherited by a process started now) and return the handler to restore; ``None`` off the
    main thread, where handlers cannot be set."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_pool(
    jobs: list[SourceJob], setup: WorkerSetup, workers: int, on_done: Callable[[SourceJob, SourceResult], None]
) -> list[SourceResult]:
    """Track ``jobs`` in ``workers`` processes (:func:`pool_context`; the longest sources first); ``on_done`` is
    called in this process as each one finishes. Returns the results in the order of ``jobs``."""
    from concurrent.futures import ProcessPoolExecutor, as_completed

    results: list[SourceResult | None] = [None] * len(jobs)
    order = sorted(range(len(jobs)), key=lambda i: -jobs[i].frames)
    warm_up(setup.config.threads)  # (already running when run_track started it)
    ctx = pool_context()
    pool = ProcessPoolExecutor(min(workers, len(jobs)), mp_context=ctx, initializer=init_worker, initargs=(setup,))
    try:
        futures = {pool.submit(track_job, setup, jobs[i]): i for i in order}
        for fut in as_completed(futures):
            i = futures[fut]
            try:
                res = fut.result()
            except Exception as exc:  # the process died (killed, out of memory): BrokenProcessPool
                res = SourceResult(jobs[i].name, error=f"worker process died ({one_line(exc)})")
            results[i] = res
            on_done(jobs[i], res)
    except BaseException:  # Ctrl-C (the workers got it too and stop) or a bug here: drop what has not started
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown()
    return [r for r in results if r is not None]


def run_ray(
    jobs: list[SourceJob],
    setup: WorkerSetup,
    workers: int,
    address: str | None,
    on_done: Callable[[SourceJob, SourceResult], None],
) -> list[SourceResult]:
    """Track ``jobs`` as Ray tasks, one per source, each asking for ``threads`` CPUs: on the cluster at
    ``address`` (or ``$RAY_ADDRESS``), else on a local Ray instance of ``workers * threads`` CPUs; when Ray is
    already initialised in this process (a library caller's ``ray.init``), on that. Returns the results in the
    order of ``jobs``."""
    ray = require_ray()
    started = False
    if not ray.is_initialized():
        address = address or os.environ.get("RAY_ADDRESS") or None
        where = {"address": address} if address else {"num_cpus": workers * setup.config.threads}
        try:
            ray.init(**where, include_dashboard=False, logging_level="warning", configure_logging=True)
        except (ValueError, ConnectionError, TimeoutError, RuntimeError) as exc:  # no cluster there, no ray[client]
            first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            raise SctmotError(f"--engine ray: cannot start Ray at {address or 'a local instance'}: {first}") from None
        started = True
    try:
        task = ray.remote(num_cpus=setup.config.threads)(track_job)
        shared = ray.put(setup)
        pending = {task.remote(shared, job): i for i, job in enumerate(jobs)}
        results: list[SourceResult | None] = [None] * len(jobs)
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            i = pending.pop(done[0])
            try:
                res = ray.get(done[0])
            except Exception as exc:  # the task's worker died, or the cluster lost it
                res = SourceResult(jobs[i].name, error=f"Ray task failed ({one_line(exc)})")
            results[i] = res
            on_done(jobs[i], res)
    finally:
        if started:
            ray.shutdown()
    return [r for r in results if r is not None]


def worker_threads(threads: int) -> int:
    """A worker's CPU threads: the config's, or 1 when it leaves them to torch (0)."""
    return threads if threads > 0 else 1
