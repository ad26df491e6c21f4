"""Named sequence splits, so every command can be pointed at the same held-out sequences.

Our UAVSwarm validation split: 8 of the 36 distributed UAVSwarm training sequences, chosen to
cover swarm sizes (3 to 32 UAVs) and image sizes (640 to 1919 px wide). They are kept out of
every model we train and ship (SMTP, EqMotion, tracker tuning).

Example:
    >>> from sctmot.io.splits import split_names
    >>> split_names("uavswarm-val")[:2]
    ['UAVSwarm-03', 'UAVSwarm-15']
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable
from pathlib import Path

from sctmot.errors import SctmotError
from sctmot.io.mot import Sequence, discover_sequences

UAVSWARM_VAL: tuple[str, ...] = (
    "UAVSwarm-03",
    "UAVSwarm-15",
    "UAVSwarm-25",
    "UAVSwarm-37",
    "UAVSwarm-43",
    "UAVSwarm-51",
    "UAVSwarm-63",
    "UAVSwarm-69",
)

SPLITS = ("all", "uavswarm-train", "uavswarm-val")


def split_names(split: str) -> list[str]:
    """The explicit sequence names of a named held-out split (``uavswarm-val``)."""
    if split == "uavswarm-val":
        return list(UAVSWARM_VAL)
    raise SctmotError(f"split {split!r} has no fixed name list; known splits: {', '.join(SPLITS)}")


def select_split(seqs: list[Sequence], split: str = "all") -> list[Sequence]:
    """Filter sequences by a named split.

    Args:
        seqs: sequences from :func:`~sctmot.io.mot.discover_sequences`.
        split: ``all`` (no filter), ``uavswarm-val`` (the 8 held-out sequences) or
            ``uavswarm-train`` (everything else).

    Raises:
        SctmotError: unknown split name, or a split that leaves no sequence.
    """
    if split == "all":
        out = list(seqs)
    elif split == "uavswarm-val":
        out = [s for s in seqs if s.name in UAVSWARM_VAL]
    elif split == "uavswarm-train":
        out = [s for s in seqs if s.name not in UAVSWARM_VAL]
    else:
        raise SctmotError(f"unknown split {split!r}; known: {', '.join(SPLITS)}")
    if not out:
        raise SctmotError(f"split {split!r} selects no sequence")
    return out


def discover_roots(
    roots: str | Path | Iterable[str | Path], split: str = "all", flag: str = "--data"
) -> list[Sequence]:
    """The sequences of one or more dataset roots (a comma-separated string or a list), each filtered by ``split``.

    Args:
        roots: e.g. ``"../shared/data/uavswarm/train,data/synthswarm/train"``.
        split: named split applied to every root (:func:`select_split`).
        flag: the option named in the error for an empty list.
    """
    items = [r for r in str(roots).split(",") if r] if isinstance(roots, (str, Path)) else [str(r) for r in roots]
    if not items:
        raise SctmotError(f"{flag}: give at least one dataset root")
    seqs = [s for root in items for s in select_split(discover_sequences(root), split)]
    paths = [s.path.resolve() for s in seqs]
    twice = next((s for s, p in zip(seqs, paths, strict=True) if paths.count(p) > 1), None)
    if twice is not None:  # it would count twice in every total
        raise SctmotError(f"{flag} {roots}: sequence {twice.path} is given twice")
    return seqs


def with_images(seqs: list[Sequence], why: str = "the detector runs on frames", every: bool = False) -> list[Sequence]:
    """The sequences that have an image folder (``img1/``): the others are skipped with a warning each, or, with
    ``every`` (a run that scores every sequence), the first is an error naming its folder; an error naming ``why``
    when none has one."""
    found = [s for s in seqs if s.has_images]
    if not found:
        raise SctmotError(f"none of the sequences has images (img1/); {why}")
    for seq in (s for s in seqs if not s.has_images):
        if every:
            raise SctmotError(f"{seq.path}: no frames in {seq.img_dir.name}/ (gt only); {why}, on every sequence")
        warnings.warn(f"{seq.name}: no frames in {seq.img_dir.name}/ (gt only), skipped", stacklevel=2)
    return found
