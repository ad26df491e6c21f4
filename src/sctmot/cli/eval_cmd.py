"""``sctmot eval``: score tracker results against MOTChallenge gt with TrackEval."""

from __future__ import annotations

import warnings
from pathlib import Path

import click

from sctmot.cli.options import PathArg, dataset_root_option, output_file, split_option
from sctmot.errors import SctmotError
from sctmot.io.report import check_not_an_input


@click.command("eval")
@dataset_root_option("--gt", "gt_root")
@click.option(
    "--results",
    "results_dir",
    required=True,
    type=PathArg(path_type=Path),
    help="Folder of tracker results RES/<SEQ>.txt (frame,id,x,y,w,h,score,-1,-1,-1). A missing file scores as empty.",
)
@click.option(
    "--json",
    "json_out",
    type=PathArg(path_type=Path),
    callback=output_file,
    help="Also write the scores as JSON here.",
)
@click.option(
    "--switches",
    "switches_out",
    type=PathArg(path_type=Path),
    callback=output_file,
    help="Also write every identity switch (the IDSW column, one CSV row each: frame, gt id, the track before and "
    "after, and whether the new track jumped from another UAV, was new or returned) here.",
)
@split_option("Evaluate only this named split of the gt sequences.")
def eval_cmd(gt_root: Path, results_dir: Path, json_out: Path | None, switches_out: Path | None, split: str) -> None:
    """Score tracker results with TrackEval: HOTA, DetA, AssA, MOTA, IDF1 (percent), IDSW, FP, FN.

    Every gt box counts as the evaluated class (TrackEval's class 1), gt rows with conf 0 are
    ignored. Prints one row per sequence and a COMBINED row; warns about sequences without a result
    file (scored as empty) and, with --split all, about result files that name no gt sequence.

    With --switches, each identity switch is listed: "jump" (the new track had been on another UAV:
    two identities crossed), "new" (the track had matched no UAV: the old one was lost and a new one
    started) or "return" (the track had been on this UAV before).

    \b
    Example:
      sctmot eval --gt ../shared/data/uavswarm/train --results runs/res --json scores.json
      sctmot eval --gt data/synthswarm/test --results runs/res --switches runs/res-switches.csv
    """
    from tqdm import tqdm

    from sctmot.eval.mot_metrics import EvalWarning, evaluate_tables, format_scores, load_eval_inputs
    from sctmot.io.mot import discover_sequences
    from sctmot.io.report import write_json
    from sctmot.io.splits import select_split

    names = None if split == "all" else [s.name for s in select_split(discover_sequences(gt_root), split)]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", EvalWarning)
        gts, results = load_eval_inputs(gt_root, results_dir, names)
    if not results:  # one line: it says what each "no result file" warning would
        raise SctmotError(
            f"--results {results_dir}: no result file names a gt sequence of {gt_root} (expected RES/<SEQ>.txt for "
            f"{', '.join(sorted(gts)[:3])}{', ...' if len(gts) > 3 else ''})"
        )
    inputs = {(results_dir / f"{n}.txt").resolve() for n in results}
    seqs = discover_sequences(gt_root, list(gts))
    inputs |= {s.gt_path.resolve() for s in seqs}
    outs = [(f, Path(o)) for f, o in (("--json", json_out), ("--switches", switches_out)) if o is not None]
    for flag, out in outs:
        check_not_an_input(out, flag, inputs, seqs)
    if len(outs) == 2 and outs[0][1].resolve() == outs[1][1].resolve():
        raise SctmotError(f"--json and --switches are both {json_out}: one would overwrite the other")
    for w in caught:
        if issubclass(w.category, EvalWarning):
            click.echo(f"warning: {w.message}", err=True)
        else:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    switches: list | None = None if switches_out is None else []
    with tqdm(total=len(gts), desc="eval", unit="seq") as bar:
        scores = evaluate_tables(gts, results, progress=lambda _: bar.update(), switches=switches)
    click.echo(format_scores(scores))
    if json_out is not None:
        click.echo(f"wrote {write_json(json_out, scores)}")
    if switches is not None:
        from sctmot.eval.switches import summarize_switches, write_switches

        click.echo(f"{summarize_switches(switches)}; wrote {write_switches(switches_out, switches)}")
