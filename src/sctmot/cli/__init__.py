"""The ``sctmot`` command line: ``sctmot <verb> --help``.

Each verb lives in its own module under ``sctmot.cli`` and is imported only when used, so
``sctmot --help`` stays fast and a verb's heavy imports (torch, trackeval) load on demand.
Errors a user can cause (:class:`~sctmot.errors.SctmotError`) print as one line and exit 2; memory running out
prints as one line and exits 1.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import re
import sys

import click

from sctmot.errors import SctmotError


class LazyGroup(click.Group):
    """A click group whose subcommands are ``"module:attr"`` strings imported on first use.

    Verbs whose module is not installed are hidden, so a partial install still has a working CLI.
    """

    def __init__(self, *args, lazy: dict[str, str] | None = None, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.lazy = dict(lazy or {})

    def _available(self, name: str) -> bool:
        module = self.lazy[name].split(":")[0]
        return importlib.util.find_spec(module) is not None

    def list_commands(self, ctx: click.Context) -> list[str]:
        names = set(super().list_commands(ctx)) | {n for n in self.lazy if self._available(n)}
        return sorted(names)

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        if name in self.lazy and self._available(name):
            module, attr = self.lazy[name].split(":")
            return getattr(importlib.import_module(module), attr)
        return super().get_command(ctx, name)


@click.group(
    cls=LazyGroup,
    lazy={
        "motion": "sctmot.cli.train_motion_cmd:train_motion",
        "detector": "sctmot.cli.train_detector_cmd:train_detector",
        "appearance": "sctmot.cli.train_appearance_cmd:train_appearance",
        "assoc": "sctmot.cli.train_assoc_cmd:train_assoc",
        "fusion": "sctmot.cli.train_fusion_cmd:train_fusion",
    },
)
def train() -> None:
    """Train a model: ``sctmot train motion`` (SMTP/EqMotion), ``detector``, ``appearance`` (L_asso) or ``assoc``
    (stage 2: SMTP with appearance queries E, L_motion + L_asso) or ``fusion`` (stage 3: TG-STFF in the detector)."""


@click.group(
    cls=LazyGroup,
    lazy={
        "backend": "sctmot.cli.bench_backend_cmd:bench_backend",
        "simulator": "sctmot.cli.bench_simulator_cmd:bench_simulator",
        "detector": "sctmot.cli.bench_detector_cmd:bench_detector",
        "pipeline": "sctmot.cli.bench_pipeline_cmd:bench_pipeline",
        "paper": "sctmot.cli.bench_paper_cmd:bench_paper",
        "appearance": "sctmot.cli.bench_appearance_cmd:bench_appearance",
    },
)
def bench() -> None:
    """Benchmarks that print a table and write JSON (speed figures are ratios in one run)."""


@click.group(
    cls=LazyGroup,
    lazy={
        "eval": "sctmot.cli.eval_cmd:eval_cmd",
        "perturb": "sctmot.cli.perturb_cmd:perturb",
        "simulate": "sctmot.cli.simulate_cmd:simulate",
        "forecast": "sctmot.cli.forecast_cmd:forecast",
        "detect": "sctmot.cli.detect_cmd:detect",
        "track": "sctmot.cli.track_cmd:track",
        "eval-detector": "sctmot.cli.eval_detector_cmd:eval_detector",
        "eval-appearance": "sctmot.cli.eval_appearance_cmd:eval_appearance",
        "demo": "sctmot.cli.demo_cmd:demo",
        "export": "sctmot.cli.export_cmd:export",
    },
    context_settings={"help_option_names": ["-h", "--help"]},
)
@click.version_option(package_name="sctmot")
def cli() -> None:
    """SCT-MOT: multi-UAV swarm tracking with swarm-aware motion prediction (SMTP).

    Data is MOTChallenge-format throughout: a dataset root is a folder of sequence folders,
    each with seqinfo.ini, gt/gt.txt and (when there are images) img1/.
    """


cli.add_command(train)
cli.add_command(bench)


#: OpenCV's and FFmpeg's own log levels for the command line (a value you set is kept): their messages ("moov atom
#: not found", camera probes) repeat, in their words, what the one ``error:`` or ``warning:`` line says.
OPENCV_QUIET = {"OPENCV_LOG_LEVEL": "OFF", "OPENCV_FFMPEG_LOGLEVEL": "-8"}


def _open_bars() -> list:
    """The progress bars (tqdm's) open now."""
    tqdm = getattr(sys.modules.get("tqdm"), "tqdm", None)
    return list(getattr(tqdm, "_instances", ()))


def _close_bars() -> None:
    """Close the progress bars still open (a run stopped by an error inside one), so the error is a line of its own
    and not the tail of the bar's."""
    for bar in _open_bars():
        bar.close()


#: How an allocation that failed reads: NumPy's MemoryError and torch's CPU allocator name the size, CUDA's too
#: ("Tried to allocate 20.00 GiB"); a size beyond any memory overflows torch's storage size.
_ASKED = re.compile(r"allocate (\d+ bytes|[\d.]+ [KMGTPE]iB)", re.IGNORECASE)
_TORCH_OUT_OF_MEMORY = ("can't allocate memory", "out of memory", "Storage size calculation overflowed")


def _out_of_memory(exc: BaseException) -> str | None:
    """The one-line error of ``exc`` when it is memory running out (a ``MemoryError``, or torch's ``RuntimeError``
    saying so), else ``None``.

    Example:
        >>> _out_of_memory(RuntimeError("DefaultCPUAllocator: can't allocate memory: you tried to allocate 3221225472 "
        ...                             "bytes. Error code 12 (Cannot allocate memory)"))
        'out of memory (3.0 GiB asked for at once); smaller sizes or counts need less'
        >>> _out_of_memory(RuntimeError("expected a tensor")) is None
        True
    """
    text = str(exc)
    if not isinstance(exc, MemoryError) and not any(s in text for s in _TORCH_OUT_OF_MEMORY):
        return None
    m = _ASKED.search(text)
    asked = m.group(1) if m else ""
    if asked.endswith(" bytes"):  # torch's CPU allocator: in the units the others use
        n = int(asked.split()[0])
        exp = min(max((n.bit_length() - 1) // 10, 0), 6)
        asked = f"{n / 1024**exp:.1f} {['bytes', 'KiB', 'MiB', 'GiB', 'TiB', 'PiB', 'EiB'][exp]}"
    where = f" ({asked} asked for at once)" if asked else ""
    return f"out of memory{where}; smaller sizes or counts need less"


def _one_line_warning(message, category, filename, lineno, line=None) -> str:
    """A warning as one ``warning:`` line; on a new line when a progress bar is open, not at the tail of the bar's
    (the bar goes on below it)."""
    return ("\n" if _open_bars() else "") + f"warning: {message}\n"


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``sctmot`` console script (warnings print as one ``warning:`` line)."""
    import warnings

    from sctmot.threads import passive_openmp

    passive_openmp()  # before torch starts: its CPU pool sleeps, not spins, while it waits (sctmot.threads)
    for var, quiet in OPENCV_QUIET.items():  # what OpenCV and FFmpeg print beside our one error line
        os.environ.setdefault(var, quiet)
    warnings.formatwarning = _one_line_warning
    args = sys.argv[1:] if argv is None else list(argv)
    try:
        cli.main(args=args or ["--help"], prog_name="sctmot", standalone_mode=False)  # alone: the overview
    except SctmotError as exc:
        _close_bars()
        click.echo(f"error: {exc}", err=True)
        sys.exit(2)
    except click.exceptions.Abort as exc:  # click's form of Ctrl-C (after its new line), or a prompt refused
        _close_bars()
        click.echo("interrupted" if isinstance(exc.__cause__, KeyboardInterrupt) else "aborted", err=True)
        sys.exit(130)
    except click.UsageError as exc:  # a bad flag or value: one line, like every other user mistake
        where = exc.ctx.command_path if exc.ctx is not None else "sctmot"
        click.echo(f"error: {exc.format_message()} (see '{where} --help')", err=True)
        sys.exit(exc.exit_code)
    except click.ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    except OSError as exc:  # a file that could not be read or written after all (the verbs check theirs first)
        _close_bars()
        where = f" {exc.filename}" if exc.filename else ""
        click.echo(f"error:{where} {exc.strerror or exc}", err=True)
        sys.exit(2)
    except KeyboardInterrupt:
        _close_bars()
        click.echo("interrupted", err=True)
        sys.exit(130)
    except (MemoryError, RuntimeError) as exc:  # a size the machine cannot hold (--input 16384x16384, huge batches)
        message = _out_of_memory(exc)
        if message is None:
            raise
        _close_bars()
        click.echo(f"error: {message}", err=True)
        sys.exit(1)
