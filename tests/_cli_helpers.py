"""The command line as the tests drive it."""

from __future__ import annotations

from sctmot.cli import main


def run_cli(args: list[str]) -> int:
    """The exit status of ``sctmot ARGS`` (0 also when ``main`` returns without raising ``SystemExit``)."""
    try:
        main(args)
    except SystemExit as exc:
        return int(exc.code or 0)
    return 0
