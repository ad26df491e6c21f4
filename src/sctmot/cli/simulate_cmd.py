"""``sctmot simulate``: render SynthSwarm sequences (or replay an existing gt) in MOTChallenge layout."""

from __future__ import annotations

from pathlib import Path

import click

from sctmot.cli.options import PathArg, split_option
from sctmot.errors import SctmotError


@click.command("simulate")
@click.option(
    "--out",
    "out",
    required=True,
    type=PathArg(file_okay=False, path_type=Path),
    help="Output root: OUT/SEQ (flat presets) or OUT/{train,val,test}/SEQ (presets with splits). A sequence "
    "folder of the same name already there is rendered again (its frames replaced: the same seed gives the same "
    "files); other folders are left alone.",
)
@click.option(
    "--preset",
    default="mini",
    show_default=True,
    help="mini (3 x 40 frames, 320x192), synthswarm (benchmark, 24/6/10 sequences at 640x384), "
    "paper (1920x1080, 12/8), or a YAML file with SimPreset fields.",
)
@click.option(
    "--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Dataset seed: same seed, identical files."
)
@click.option(
    "--sequences",
    type=click.IntRange(1, 10_000),  # sctmot.sim.presets.MAX_SEQUENCES
    default=None,
    help="Sequences per split (overrides the preset).",
)
@click.option(
    "--frames",
    type=click.IntRange(1, 100_000),  # sctmot.sim.presets.MAX_FRAMES
    default=None,
    help="Frames per sequence (overrides the preset's length range).",
)
@click.option("--size", default=None, metavar="WxH", help="Frame size, e.g. 640x384 (overrides the preset).")
@click.option("--preview", is_flag=True, help="Also write OUT/preview.png: frames with gt boxes and ids.")
@click.option(
    "--replay",
    "replay",
    type=PathArg(path_type=Path),
    default=None,
    help="Render the trajectories of an existing MOT gt root (e.g. UAVSwarm/train) instead: same "
    "frames, image sizes, boxes and ids (--preset, --sequences, --frames and --size do not go with it).",
)
@split_option("With --replay: the named split of the replayed gt root.")
def simulate(
    out: Path,
    preset: str,
    seed: int,
    sequences: int | None,
    frames: int | None,
    size: str | None,
    preview: bool,
    replay: Path | None,
    split: str,
) -> None:
    """Render swarm video with ground truth (MOTChallenge: img1/*.jpg, gt/gt.txt, seqinfo.ini).

    Example: sctmot simulate --out data/synthswarm --preset synthswarm --seed 0 --preview
    """
    from sctmot.io.frames import parse_size
    from sctmot.io.mot import discover_sequences
    from sctmot.io.report import check_output_dir, check_output_file
    from sctmot.io.splits import select_split
    from sctmot.sim.presets import load_preset
    from sctmot.sim.writer import simulate_dataset
    from sctmot.viz.preview import write_preview

    if replay is not None:
        ctx = click.get_current_context()
        given = {"--preset": ctx.get_parameter_source("preset") is not click.core.ParameterSource.DEFAULT}
        given |= {"--sequences": sequences is not None, "--frames": frames is not None, "--size": size is not None}
        unused = [flag for flag, set_ in given.items() if set_]
        if unused:
            raise click.UsageError(
                f"--replay renders the replayed gt's own sequences, lengths and sizes: {', '.join(unused)} would "
                "not be used"
            )
    frame_size = parse_size(size) if size else None
    if preview:
        check_output_file(out / "preview.png", "--preview")
    if replay is not None:
        from sctmot.sim.replay import check_replay_out, replay_dataset

        if not replay.exists():
            raise SctmotError(f"--replay {replay}: no such directory")
        seqs = select_split(discover_sequences(replay), split)
        for seq in seqs:
            seq.load_gt()  # every gt file is checked before the first frame is drawn
        check_replay_out(seqs, out)
        check_output_dir(out)
        written = replay_dataset(replay, out, seed=seed, split=split, progress=True)
    else:
        load_preset(preset)  # a bad preset fails before the output folder is made
        check_output_dir(out)
        written = simulate_dataset(
            out, preset, seed=seed, sequences=sequences, frames=frames, size=frame_size, progress=True
        )
    if preview:
        write_preview(written, out / "preview.png")
    note = f"; preview: {out / 'preview.png'}" if preview else ""
    click.echo(f"wrote {len(written)} sequence(s) under {out}{note}")
