"""``sctmot eval``: score tracker results against MOTChallenge gt with TrackEval."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import click

from sctmot.cli.options import dataset_root_option, split_option


def format_table(scores: dict[str, dict]) -> str:
    """The per-sequence + COMBINED table printed by ``sctmot eval``.

    Example:
        >>> row = {"HOTA": 100.0, "DetA": 100.0, "AssA": 100.0, "MOTA": 100.0, "IDF1": 100.0,
        ...        "IDSW": 0, "FP": 0, "FN": 0}
        >>> print(format_table({"sequences": {"S1": row}, "combined": row}).splitlines()[-1])
        COMBINED  100.00  100.00  100.00  100.00  100.00     0     0     0
    """
    from sctmot.eval.mot_metrics import METRIC_KEYS

    rows = {**scores["sequences"], "COMBINED": scores["combined"]}
    width = max(len("sequence"), *(len(n) for n in rows))
    counts = ("IDSW", "FP", "FN")
    head = f"{'sequence':<{width}}" + "".join(f"{k:>6}" if k in counts else f"{k:>8}" for k in METRIC_KEYS)
    lines = [head]
    for name, r in rows.items():
        cells = "".join(f"{r[k]:>6d}" if isinstance(r[k], int) else f"{r[k]:>8.2f}" for k in METRIC_KEYS)
        lines.append(f"{name:<{width}}{cells}")
    return "\n".join(lines)


@click.command("eval")
@dataset_root_option("--gt", "gt_root")
@click.option(
    "--results",
    "results_dir",
    required=True,
    type=click.Path(path_type=Path),
    help="Folder of tracker results RES/<SEQ>.txt (frame,id,x,y,w,h,score,-1,-1,-1). A missing file scores as empty.",
)
@click.option("--json", "json_out", type=click.Path(path_type=Path), help="Also write the scores as JSON here.")
@split_option("Evaluate only this named split of the gt sequences.")
def eval_cmd(gt_root: Path, results_dir: Path, json_out: Path | None, split: str) -> None:
    """Score tracker results with TrackEval: HOTA, DetA, AssA, MOTA, IDF1 (percent), IDSW, FP, FN.

    Every gt box counts as the evaluated class (TrackEval's class 1), gt rows with conf 0 are
    ignored. Prints one row per sequence and a COMBINED row; warns about sequences without a result
    file (scored as empty) and, with --split all, about result files that name no gt sequence.

    \b
    Example:
      sctmot eval --gt ../shared/data/uavswarm/train --results runs/res --json scores.json
    """
    from tqdm import tqdm

    from sctmot.eval.mot_metrics import EvalWarning, evaluate_tables, load_eval_inputs
    from sctmot.io.mot import discover_sequences
    from sctmot.io.splits import select_split

    names = None if split == "all" else [s.name for s in select_split(discover_sequences(gt_root), split)]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", EvalWarning)
        gts, results = load_eval_inputs(gt_root, results_dir, names)
    for w in caught:
        if issubclass(w.category, EvalWarning):
            click.echo(f"warning: {w.message}", err=True)
        else:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    with tqdm(total=len(gts), desc="eval", unit="seq") as bar:
        scores = evaluate_tables(gts, results, progress=lambda _: bar.update())
    click.echo(format_table(scores))
    if json_out is not None:
        json_out.parent.mkdir(parents=True, exist_ok=True)
        json_out.write_text(json.dumps(scores, indent=2) + "\n")
        click.echo(f"wrote {json_out}")
