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

from collections.abc import Callable
from pathlib import Path

import click

from sctmot.io.splits import SPLITS

DATASET_ROOT_HELP = (
    "Dataset root: a folder of MOTChallenge sequence folders (SEQ/seqinfo.ini, SEQ/gt/gt.txt), or one sequence."
)


def split_option(help: str = "Use only this named split of the sequences.") -> Callable:
    """``--split all|uavswarm-train|uavswarm-val`` (see :mod:`sctmot.io.splits`), default ``all``."""
    return click.option("--split", type=click.Choice(SPLITS), default="all", show_default=True, help=help)


def dataset_root_option(flag: str, dest: str, help: str = DATASET_ROOT_HELP) -> Callable:
    """A required dataset-root path option such as ``--gt`` or ``--seqs``, passed as ``dest``."""
    return click.option(flag, dest, required=True, type=click.Path(path_type=Path), help=help)
