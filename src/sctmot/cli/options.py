"""Click options shared by several verbs, so each is defined (and validated) once.

Example:
    >>> import click
    >>> @click.command()
    ... @split_option("Split to use.")
    ... def cmd(split): ...
    >>> [p.name for p in cmd.params]
    ['split']
"""

from __future__ import annotations

import math
import re
import shlex
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import click

from sctmot.io.splits import SPLITS

DATASET_ROOT_HELP = (
    "Dataset root: a folder of MOTChallenge sequence folders (SEQ/seqinfo.ini, SEQ/gt/gt.txt), or one sequence."
)


class PathArg(click.Path):
    """``click.Path`` that refuses an empty value: ``--out ""`` is the current folder to ``pathlib`` and would
    write there unasked."""

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if isinstance(value, str) and not value.strip():
            self.fail("an empty path; give a file or folder name ('.' for the current folder)", param, ctx)
        return super().convert(value, param, ctx)


def split_option(help: str = "Use only this named split of the sequences.") -> Callable:
    """``--split all|uavswarm-train|uavswarm-val`` (see :mod:`sctmot.io.splits`), default ``all``."""
    return click.option("--split", type=click.Choice(SPLITS), default="all", show_default=True, help=help)


def dataset_root_option(flag: str, dest: str, help: str = DATASET_ROOT_HELP) -> Callable:
    """A required dataset-root path option such as ``--gt`` or ``--seqs``, passed as ``dest``."""
    return click.option(flag, dest, required=True, type=PathArg(path_type=Path), help=help)


def _parse_input_size(ctx: click.Context, param: click.Parameter, value: str | None) -> tuple[int, int] | None:
    from sctmot.io.frames import parse_size

    return None if value is None else parse_size(value, "--input", multiple=32)


def input_size_option(default_help: str = "the weights' own input size") -> Callable:
    """``--input WxH``: the detector's network input (letterboxed), parsed to ``(W, H)``, ``None`` when not given."""
    return click.option(
        "--input",
        "input_size",
        default=None,
        metavar="WxH",
        callback=_parse_input_size,
        help=f"Network input WxH, multiples of 32; frames are letterboxed into it. Default: {default_help}.",
    )


def set_option(what: str = "the tracker config") -> Callable:
    """``--set KEY=VALUE`` (repeatable): override one field of ``what`` after ``--config`` (dotted for nested
    fields, values read as YAML), e.g. ``--set spatial.sigma=1.0 --set smooth_history=false``."""
    return click.option(
        "--set",
        "overrides",
        multiple=True,
        metavar="KEY=VALUE",
        help=f"Override a field of {what} after --config (dotted for nested fields, e.g. --set spatial.sigma=1.0). "
        "Repeatable.",
    )


def command_line(ctx: click.Context) -> str:
    """The running command with every option given spelled out (stored with trained weights, to reproduce them)."""
    parts = ["sctmot", *ctx.command_path.split()[1:]]
    for param in ctx.command.params:
        value = ctx.params[param.name]
        flag = max(param.opts, key=len)
        if isinstance(value, bool):
            parts += [flag] if value else []
        elif isinstance(value, tuple):
            for v in value:
                parts += [flag, shlex.quote(str(v))]
        elif value is not None:
            parts += [flag, shlex.quote(str(value))]
    return " ".join(parts)


def appearance_options(f: Callable) -> Callable:
    """``--appearance WEIGHTS`` and ``--no-appearance`` (see :func:`with_appearance`)."""
    f = click.option(
        "--no-appearance", is_flag=True, help="Motion only (M_A = 1): the tracker without the appearance branch."
    )(f)
    return click.option(
        "--appearance",
        default=None,
        metavar="WEIGHTS",
        help="Appearance-branch weights (a path or a bundled name) for M_A; needs frames. Default: the config's.",
    )(f)


def with_appearance(cfg, appearance: str | None, no_appearance: bool):
    """The pipeline config ``cfg`` with ``--appearance`` / ``--no-appearance`` applied."""
    import dataclasses

    if appearance is not None and no_appearance:
        raise click.UsageError("--appearance and --no-appearance exclude each other")
    if appearance is None and not no_appearance:
        return cfg
    return dataclasses.replace(cfg, appearance=None if no_appearance else appearance)


class FiniteFloat(click.FloatRange):
    """A float option with optional bounds that rejects NaN and inf (click's ``FloatRange`` lets NaN pass every
    bound, since NaN fails every comparison).

    Example:
        >>> FiniteFloat(0.0, 1.0).convert("0.25", None, None)
        0.25
    """

    name = "finite float"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        rv = super().convert(value, param, ctx)
        if not math.isfinite(rv):
            self.fail(f"{value!r} is not a finite number.", param, ctx)
        return rv


def output_file(ctx: click.Context, param: click.Parameter, value: Path | None) -> Path | None:
    """click callback of an output-file option (``--json``, ``--plot``): the file must be writable, checked when
    the command line is read, before any work (:func:`~sctmot.io.report.check_output_file`)."""
    from sctmot.io.report import check_output_file

    if value is None:
        return None
    flag = max(param.opts, key=len)
    path = check_output_file(value, flag)
    if flag == "--json" and path.is_file() and not _looks_like_json(path):
        raise click.BadParameter(f"{path} exists and is no JSON report (an input file?); write the report elsewhere",
                                 ctx, param)  # fmt: skip
    return path


def _looks_like_json(path: Path) -> bool:
    """Whether ``path`` holds a JSON object or array (what a report being replaced is), or is an empty ``.json``
    file. A file that only starts like one (``[Sequence]`` of a seqinfo.ini, a TOML table) or an empty gt/det file
    is an input."""
    import json

    if path.stat().st_size == 0:
        return path.suffix.lower() == ".json"
    if path.stat().st_size > 256 << 20:  # no report of ours is that large
        return False
    try:
        return isinstance(json.loads(path.read_bytes().decode("utf-8-sig")), dict | list)  # bench detector: rows
    except (UnicodeDecodeError, ValueError):
        return False


#: What a plot can be saved as (matplotlib's raster and vector formats).
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".pdf", ".svg")


def image_file(ctx: click.Context, param: click.Parameter, value: Path | None) -> Path | None:
    """:func:`output_file` for a plot: also a file name ending in one of :data:`IMAGE_SUFFIXES`."""
    if value is not None and value.suffix.lower() not in IMAGE_SUFFIXES:
        raise click.BadParameter(f"{value}: a plot is saved as {', '.join(IMAGE_SUFFIXES)}", ctx, param)
    return output_file(ctx, param, value)


def json_option(help: str) -> Callable:
    """The ``--json`` option of a reporting verb (parameter ``json_out``), checked writable before any work."""
    return click.option("--json", "json_out", type=PathArg(path_type=Path), default=None, callback=output_file,
                        help=help)  # fmt: skip


def check_device(ctx: click.Context, param: click.Parameter, value: str) -> str:
    """click callback of ``--device``: ``cpu``, ``cuda`` or ``cuda:N``, a CUDA device only where torch sees one."""
    if not re.fullmatch(r"cpu|cuda(:\d+)?", value):
        raise click.BadParameter(f"expected cpu, cuda or cuda:N, got {value!r}", ctx, param)
    if value.startswith("cuda"):
        import torch

        count = torch.cuda.device_count() if torch.cuda.is_available() else 0
        index = int(value.partition(":")[2] or 0)
        if index >= count:
            have = f"{count} CUDA device(s)" if count else "no CUDA device (torch.cuda.is_available() is False)"
            raise click.BadParameter(f"{value}: this machine has {have}; use --device cpu", ctx, param)
    return value


def check_train_device(ctx: click.Context, param: click.Parameter, value: str) -> str:
    """click callback of a trainer's ``--device``: ``auto`` (CUDA when torch sees a device, else the CPU), ``cpu``
    or ``cuda`` (each torchrun process takes the GPU of its local rank, so no ``cuda:N``)."""
    if value not in ("auto", "cpu", "cuda"):
        raise click.BadParameter(f"expected auto, cpu or cuda, got {value!r}", ctx, param)
    return value if value != "cuda" else check_device(ctx, param, value)


def recipe_field(name: str, text: str, kind: Any = float) -> Callable:
    """An option of a ``train`` verb that overrides its recipe's field only when given (default: the recipe's)."""
    return click.option(name, type=kind, default=None, help=f"{text} Default: the recipe's.")


def recipe_help(config: str, bundled: str) -> str:
    """The ``--config`` help of a ``train`` verb whose recipes are ``config`` YAMLs (``bundled``: their names)."""
    return (
        f"Recipe: a {config} YAML or a bundled name ({bundled}: the recipe of the shipped weights). Flags given on "
        "the command line override its fields. Default: the built-in defaults."
    )


def train_data_options(data_example: str, val_help: str, recipe: str, out_help: str) -> Callable:
    """The options every epoch-based ``train`` verb takes: ``--data``, ``--val``, ``--split``, ``--config`` (its
    recipe's help, :func:`recipe_help` of ``recipe = "ConfigClass:bundled-name"``), ``--out``, ``--threads``,
    ``--resume``."""
    config, bundled = recipe.split(":")

    def deco(f: Callable) -> Callable:
        for opt in reversed([
            click.option("--data", required=True, help="Comma-separated dataset roots of MOTChallenge sequences "
                         f"with img1/ and gt/gt.txt, e.g. {data_example}."),
            click.option("--val", "val_data", default=None, help=val_help),
            split_option("Named split applied to every --data root."),
            click.option("--config", "recipe", default=None, help=recipe_help(config, bundled)),
            click.option("--out", required=True, type=PathArg(path_type=Path), help=out_help),
            click.option("--threads", type=click.IntRange(1, 1024), default=2, show_default=True,
                         help="torch CPU threads."),
            click.option("--resume", is_flag=True, help="Continue from OUT.ckpt when it exists (after an "
                         "interruption)."),
        ]):  # fmt: skip
            f = opt(f)
        return f

    return deco


def check_train_output(out: Path, *also: Path, inputs: Iterable[Any] = (), weights: Iterable[Any] = ()) -> None:
    """Check, before any training work, that a ``train`` verb can write ``--out`` ``out`` (a ``.safetensors``
    file), its checkpoint ``<out>.ckpt`` and the files ``also`` (other outputs next to it): the folder is created
    when missing; a parent that is a file, a folder where a file goes, no write permission, or a place inside one
    of the training sequences ``inputs`` (whose gt, seqinfo or frames the weights would replace) is one
    :class:`SctmotError`."""
    import os

    from sctmot.errors import SctmotError
    from sctmot.io.report import check_not_an_input, check_output_dir, check_outside
    from sctmot.train.engine import checkpoint_path

    if out.is_dir() or not out.name:
        raise SctmotError(f"--out {out}: is a folder; give the .safetensors file to write")
    if out.suffix != ".safetensors":
        raise SctmotError(f"--out {out}: weights are written as .safetensors; name the file OUT.safetensors")
    check_outside(out, inputs, "--out")
    starts = [_weights_file(w) for w in weights]  # the weights the run starts from (--init, --smtp, ...)
    for path in (out, checkpoint_path(out), *also):
        check_not_an_input(path, "--out", starts)
    check_output_dir(out.parent)
    for path in (out, checkpoint_path(out), *also):
        if path.is_dir():
            raise SctmotError(f"--out {out}: {path} is a folder, where the run writes a file")
        if path.exists() and not os.access(path, os.W_OK):
            raise SctmotError(f"--out {out}: {path} is not writable")


def _weights_file(name_or_path: Any) -> Path | None:
    """The file of a weights argument (a path or a bundled name), ``None`` when there is none."""
    from sctmot.errors import SctmotError
    from sctmot.io.weights import resolve_weights

    try:
        return resolve_weights(name_or_path) if name_or_path else None
    except (SctmotError, TypeError):
        return None


def train_inputs(
    data: str,
    val_data: str | None,
    split: str,
    out: Path,
    why: str,
    also: tuple[Path, ...] = (),
    weights: Iterable[Any] = (),
) -> tuple[list, list | None]:
    """The training and validation sequences of a ``train`` verb (images required: ``why`` says what needs them),
    after checking that ``out``, its checkpoint and ``also`` can be written (:func:`check_train_output`)."""
    from sctmot.io.splits import discover_roots, with_images

    seqs = with_images(discover_roots(data, split, "--data"), why)
    val = with_images(discover_roots(val_data, "all", "--val"), why) if val_data else None
    check_train_output(out, *also, inputs=[*seqs, *(val or [])], weights=weights)
    return seqs, val


def train_info(data: str, val_data: str | None, recipe: str | None) -> dict[str, Any]:
    """The provenance a ``train`` verb stores with its weights: the command line, data, validation and recipe."""
    return {"command": command_line(click.get_current_context()), "data": data, "val": val_data, "recipe": recipe}
