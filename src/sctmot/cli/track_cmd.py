"""``sctmot track``: track UAVs in videos, image folders and MOT sequences; MOT results and annotated video out.

Examples:
    sctmot track flight.mp4 --out runs/flight --save-video
    sctmot track data/synthswarm/test --out runs/test
    sctmot track ../shared/data/uavswarm/train --split uavswarm-val --detections runs/det-medium --out runs/res
    sctmot track clips/*.mp4 --out runs/clips --workers 4
"""

from __future__ import annotations

import sys
from pathlib import Path

import click

from sctmot.cli.options import (
    FiniteFloat,
    PathArg,
    appearance_options,
    input_size_option,
    set_option,
    split_option,
    with_appearance,
)


@click.command("track")
@click.argument("sources", nargs=-1, type=PathArg(path_type=Path))
@click.option(
    "--seqs",
    "seqs_root",
    type=PathArg(path_type=Path),
    default=None,
    help="A dataset root (folder of MOT sequences) or one sequence: the same as giving it as SOURCE.",
)
@click.option("--out", required=True, type=PathArg(path_type=Path), help="Output folder: OUT/<name>.txt (+ .mp4).")
@click.option(
    "--detections",
    default=None,
    help="Track these detections instead of running the detector: a folder of DET/<SEQ>.txt files "
    "(frame,-1,x,y,w,h,score,...), or 'public' for each sequence's own SEQ/det/det.txt. MOT sequences only. "
    "Default: the detector runs live on the frames; a sequence without images uses its det/det.txt.",
)
@click.option("--save-video", is_flag=True, help="Also write OUT/<name>.mp4: boxes, ids, trails, coasting tracks.")
@click.option(
    "--config",
    "config",
    default=None,
    help="A pipeline YAML (bundled: pipeline) or a tracker YAML (tracker, tracker-raw, tracker-kalman). "
    "Default: the built-in defaults.",
)
@set_option("the pipeline config (tracker fields need no prefix, e.g. --set spatial.sigma=0.8 --set min_score=0.1)")
@click.option("--predictor", default=None, help="Motion predictor: smtp (default), eqmotion, kalman, cv.")
@click.option(
    "--weights",
    default=None,
    help="Weights file or bundled name (e.g. smtp-T12) for a learned predictor (default: weights/<predictor>).",
)
@click.option("--detector", default=None, help="Detector weights, a path or a bundled name (default: the pipeline's).")
@input_size_option()
@click.option(
    "--fusion",
    type=click.Choice(["none", "tgstff", "ima"]),
    default=None,
    help="The detector's fusion hook: TG-STFF, the IMA baseline or none (default: the weights' own). On the bundled "
    "detector, tgstff and ima load the bundled trained variants; on other weights a module they do not hold starts "
    "untrained, i.e. as the identity.",
)
@click.option(
    "--cmc",
    type=click.Choice(["none", "sparse", "ecc"]),
    default=None,
    help="Camera-motion compensation (needs frames): sparse optical flow + RANSAC, or ECC. Default: the config's.",
)
@appearance_options
@click.option("--min-score", type=FiniteFloat(0.0, 1.0), default=None, help="Drop detections below (0.05).")
@click.option(
    "--threads", type=click.IntRange(0, 1024), default=None, help="CPU threads for the detector (0: one per core)."
)
@click.option(
    "--backend",
    type=click.Choice(["auto", "torch", "onnxruntime"]),
    default=None,
    help="Run our detector (unfused), the appearance branch and a learned predictor in PyTorch or from their ONNX "
    "exports through onnxruntime (exported once and cached; the export extra; same tracks to float rounding, "
    "faster on the CPU). auto: onnxruntime when the export extra is installed. Default: the config's (auto).",
)
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=1,
    show_default=True,
    help="Sources tracked at once, each in its own process on one torch thread (--threads T: T), writing the files "
    "of --workers 1 --threads 1 (T). A source that fails is reported and the others go on (exit 1). 1: all in this "
    "process.",
)
@click.option(
    "--engine",
    type=click.Choice(["local", "ray"]),
    default="local",
    show_default=True,
    help="local: this machine (--workers processes); ray: one Ray task per source (the ray extra), on the "
    "cluster at --ray-address or $RAY_ADDRESS, else on a local Ray instance of --workers CPUs.",
)
@click.option(
    "--ray-address",
    default=None,
    help="With --engine ray: the running cluster to submit to (e.g. ray://head:10001 or auto); its nodes must "
    "see the inputs and --out at the same paths.",
)
@split_option("With a dataset root: track only this named split of its sequences.")
def track(
    sources: tuple[Path, ...],
    seqs_root: Path | None,
    out: Path,
    detections: str | None,
    save_video: bool,
    config: str | None,
    overrides: tuple[str, ...],
    predictor: str | None,
    weights: str | None,
    detector: str | None,
    input_size: tuple[int, int] | None,
    fusion: str | None,
    min_score: float | None,
    cmc: str | None,
    appearance: str | None,
    no_appearance: bool,
    threads: int | None,
    backend: str | None,
    workers: int,
    engine: str,
    ray_address: str | None,
    split: str,
) -> None:
    """Track every SOURCE (a video file, an image folder, a MOT sequence or a folder of them) with SCT-MOT.

    Writes OUT/<name>.txt as frame,id,x,y,w,h,score,-1,-1,-1 (score it with `sctmot eval`), <name> being the
    sequence name or the video's stem, frame by frame: an interrupted run keeps the frames done. With
    --detections, the given detection files are tracked instead of running the detector (public detections).

    With --workers N (or --engine ray) the sources are tracked in parallel, one source per worker; every input
    is still checked first (a mistake: exit 2, nothing tracked). Of several sources, one that fails while tracked
    gets a "NAME: failed: REASON" line, the others are tracked, and the exit status is 1 (with one worker too).
    """
    from sctmot.config import parse_overrides
    from sctmot.pipeline import load_pipeline_config, run_track

    if detections is not None:
        unused = [f for f, v in (("--detector", detector), ("--input", input_size), ("--fusion", fusion)) if v]
        if unused or save_video:
            raise click.UsageError(
                f"--detections tracks the given detection files: {', '.join(unused or ['--save-video'])} would "
                "not be used (no detector runs and no video is drawn)"
            )
    items = [*sources, *([seqs_root] if seqs_root is not None else [])]
    given = {"detector": detector, "input_size": input_size, "min_score": min_score, "threads": threads}
    given |= {"fusion": fusion, "backend": backend}
    given |= {"tracker.predictor": predictor, "tracker.weights": weights, "cmc.method": cmc}
    set_params = parse_overrides(overrides, "--set")
    params = set_params | {k: v for k, v in given.items() if v is not None}
    if predictor is not None and weights is None and not {"weights", "tracker.weights"} & set(set_params):
        params["tracker.weights"] = None  # a swapped predictor does not inherit the config's weights file
    cfg = load_pipeline_config(config, params, "--set")
    cfg = with_appearance(cfg, appearance, no_appearance).check()
    if ray_address is not None and engine != "ray":
        raise click.UsageError("--ray-address needs --engine ray")
    report = run_track(items, out, cfg, detections, save_video, split, workers=workers, engine=engine,
                       address=ray_address)  # fmt: skip
    click.echo(report.format())
    if report.failed:
        sys.exit(1)  # the others' results are written; 2 stays a mistake found before any work
