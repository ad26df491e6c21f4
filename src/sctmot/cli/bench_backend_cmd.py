"""``sctmot bench backend``: SCT-MOT and baseline trackers on the same detections, one table.

Example:
    sctmot perturb --gt ../shared/data/uavswarm/train --split uavswarm-val --preset medium --seed 0 \\
        --out runs/det-medium
    sctmot bench backend --gt ../shared/data/uavswarm/train --split uavswarm-val --detections runs/det-medium \\
        --trackers sctmot,sctmot+kalman,bytetrack,ocsort --tune-on ../shared/data/uavswarm/train --json bench.json
"""

from __future__ import annotations

import json
import platform
from dataclasses import replace
from datetime import datetime, timezone
from pathlib import Path

import click
from tqdm import tqdm

from sctmot.cli.options import set_option, split_option

DEFAULT_TRACKERS = "sctmot,sctmot+kalman,sctmot+cv,sctmot+eqmotion,bytetrack,ocsort,hybridsort,botsort,deepocsort"

NOTES = (
    "Baselines run with their library defaults unless marked tuned: boxmot 25.0.0 ByteTrack, OcSort, HybridSort, "
    "BotSort, DeepOcSort (use_embeddings=False, camera-motion compensation off, no ReID weights) and roboflow "
    "trackers (rf-*). sctmot+X replaces SMTP by predictor X. Time = seconds inside update() per frame; "
    "'x ByteTrack' is the ratio to default ByteTrack in this run."
)


@click.command("backend")
@click.option("--gt", "gt_root", required=True, type=click.Path(path_type=Path), help="Dataset root with gt.")
@click.option(
    "--detections",
    required=True,
    type=click.Path(path_type=Path),
    help="Folder of detection files DET/<SEQ>.txt (e.g. from sctmot perturb).",
)
@click.option("--trackers", default=DEFAULT_TRACKERS, show_default=True, help="Comma-separated tracker specs.")
@split_option("Gt split to score.")
@click.option("--config", default=None, help="TrackerConfig YAML or preset name for the sctmot rows.")
@set_option("the sctmot rows' TrackerConfig")
@click.option(
    "--weights",
    multiple=True,
    help="NAME=PATH: weights for learned predictor NAME (smtp, eqmotion) in every sctmot row (PATH may name a "
    "bundled file, e.g. smtp-T12); a bare PATH is for smtp. Default: the bundled weights "
    "(weights/<name>-tracker.safetensors where shipped, else weights/<name>.safetensors). Repeatable.",
)
@click.option(
    "--tune-on",
    type=click.Path(path_type=Path),
    default=None,
    help="Training gt root: also add a tuned row per tracker (small grid search on its uavswarm-train split).",
)
@click.option(
    "--tune-presets", default="easy,medium,hard", show_default=True, help="Perturb presets the tuning averages over."
)
@click.option("--tune-seqs", type=int, default=8, show_default=True, help="Training sequences used for tuning.")
@click.option(
    "--params-from",
    type=click.Path(path_type=Path),
    multiple=True,
    help="Reuse the tuned parameters stored in earlier --json files instead of tuning (repeatable; later wins).",
)
@click.option("--json", "json_out", type=click.Path(path_type=Path), default=None, help="Write rows + notes here.")
def bench_backend(
    gt_root: Path,
    detections: Path,
    trackers: str,
    split: str,
    config: str | None,
    overrides: tuple[str, ...],
    weights: tuple[str, ...],
    tune_on: Path | None,
    tune_presets: str,
    tune_seqs: int,
    params_from: tuple[Path, ...],
    json_out: Path | None,
) -> None:
    """Run every tracker on the same detections in one process and print HOTA, DetA, AssA, MOTA, IDF1,
    IDSW, FP, FN and back-end time per frame with its ratio to ByteTrack."""
    from sctmot.bench.backend import (
        NOTES_TUNED,
        TrackerFactory,
        TrackerSpec,
        add_time_ratio,
        format_table,
        load_bench_inputs,
        parse_trackers,
        run_tracker,
        score_row,
        tune,
    )
    from sctmot.config import load_config, parse_overrides, with_overrides
    from sctmot.errors import SctmotError
    from sctmot.io.weights import resolve_weights
    from sctmot.tracking import TrackerConfig

    specs = parse_trackers(trackers)
    base = with_overrides(load_config(TrackerConfig, config), parse_overrides(overrides, "--set"), "--set")
    weight_files = {}
    for item in weights:
        name, sep, path = item.partition("=")
        name, path = (name, path) if sep else ("smtp", name)
        weight_files[name] = str(resolve_weights(path))
    gts, frames = load_bench_inputs(gt_root, detections, split)
    factory = TrackerFactory(base, weight_files)
    tuned: dict[str, dict] = {}
    for path in params_from:
        if not path.is_file():
            raise SctmotError(f"{path}: no such file")
        tuned.update(json.loads(path.read_text()).get("tuned", {}))
    if tune_on is not None and not params_from:
        train, _ = load_bench_inputs(tune_on, None, "uavswarm-train", limit=tune_seqs)
        presets = [p.strip() for p in tune_presets.split(",") if p.strip()]
        for spec in tqdm(specs, desc="tune", unit="tracker", leave=False):
            if spec.name in tuned:
                continue  # sctmot is tuned once (first sctmot row's predictor); its ablation rows share it
            best, tried = tune(spec, factory, train, presets, progress=tqdm.write)
            grid = [{"params": p, "mean_HOTA": h} for p, h in tried]
            tuned[spec.name] = {"params": best, "grid": grid, "presets": presets, "sequences": len(train)}
    rows_specs: list[TrackerSpec] = list(specs)
    with_tuned_row: set[str] = set()
    for spec in specs:  # one tuned row per tracker (sctmot: its first row; ablations keep the defaults)
        if spec.name in tuned and tuned[spec.name]["params"] and spec.name not in with_tuned_row:
            with_tuned_row.add(spec.name)
            rows_specs.append(replace(spec, label=f"{spec.label} (tuned)", params=tuned[spec.name]["params"]))
    rows = []
    for spec in tqdm(rows_specs, desc="bench", unit="tracker", leave=False):
        rows.append(score_row(spec, run_tracker(lambda info, s=spec: factory(s, info), frames), gts))
    add_time_ratio(rows)
    n_frames = sum(len(f) for f, _ in frames.values())
    click.echo(format_table(rows))
    click.echo(f"\n{len(gts)} sequences, {n_frames} frames. {NOTES}")
    if tuned:
        click.echo(NOTES_TUNED)
        for name, t in tuned.items():
            how = (
                f"presets {','.join(t['presets'])}, {t['sequences']} sequences"
                if "sequences" in t
                else "search settings not recorded in its --params-from file"
            )
            click.echo(f"  tuned {name}: {t['params']} ({how})")
    if json_out is not None:
        json_out.parent.mkdir(parents=True, exist_ok=True)
        doc = {
            "rows": rows,
            "tuned": tuned,
            "notes": NOTES,
            "sequences": sorted(gts),
            "frames": n_frames,
            "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "machine": platform.platform(),
        }
        json_out.write_text(json.dumps(doc, indent=2))
        click.echo(f"wrote {json_out}")
