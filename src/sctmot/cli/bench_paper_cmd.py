"""``sctmot bench paper``: every paper table this project reproduces (Tables 3, 4, 5-6, 7), in one command."""

from __future__ import annotations

from pathlib import Path

import click

from sctmot.cli.options import PathArg


@click.command("paper")
@click.option("--data", type=PathArg(path_type=Path), default=None,
              help="Root of the scored MOT sequences with images and gt (e.g. data/synthswarm/test).")  # fmt: skip
@click.option("--out", required=True, type=PathArg(path_type=Path),
              help="Folder for the detections and the report: paper.json, paper.md, paper.png.")  # fmt: skip
@click.option("--fusion", "fusion", multiple=True, metavar="NAME=WEIGHTS",
              help="A fused detector for Tables 5-6 (repeatable), e.g. tgstff=runs/tgstff.safetensors; default: "
              "the bundled detector's stage-3 files: the control (head alone), IMA and TG-STFF.")  # fmt: skip
@click.option(
    "--quick", is_flag=True, help="CI-sized smoke run on two simulated 30-frame clips (numbers mean nothing)."
)
def bench_paper(data: Path | None, out: Path, fusion: tuple[str, ...], quick: bool) -> None:
    """Reproduce the paper's tables on one detector pass: Table 7 (trackers on one detector, with the pipeline's
    fps ratio), Table 4 (motion model in the tracker), Table 3 (window T), Tables 5-6 (fusion ablation on two
    bases: the bundled stage-3 detectors, or the --fusion weights given). Prints the markdown tables and writes
    OUT/paper.{json,md,png}.

    Example: sctmot bench paper --data data/synthswarm/test --out runs/paper --fusion tgstff=runs/tgstff.safetensors
    """
    from sctmot.bench.paper import run_paper_bench
    from sctmot.errors import SctmotError
    from sctmot.io.report import check_output_dir
    from sctmot.io.weights import read_header

    if data is None and not quick:
        raise SctmotError("bench paper needs --data ROOT (or --quick)")
    if data is not None and not data.is_dir():
        raise SctmotError(f"--data {data}: no such folder")
    pairs = {}
    for item in fusion:
        name, sep, weights = item.partition("=")
        if not sep or not name or not weights:
            raise SctmotError(f"--fusion {item!r}: expected NAME=WEIGHTS")
        read_header(weights, kinds=("detector",))  # a missing file or other weights fail before any work
        pairs[name] = weights
    out = check_output_dir(out)
    report = run_paper_bench(data, out, pairs, quick)
    click.echo(report.markdown())
    click.echo(f"wrote {out / 'paper.json'}, {out / 'paper.md'}, {out / 'paper.png'}")
