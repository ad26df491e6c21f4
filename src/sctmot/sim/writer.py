"""Writing SynthSwarm sequences in MOTChallenge layout, and contact-sheet previews.

``SEQ/img1/000001.jpg ...``, ``SEQ/gt/gt.txt`` (class 1, visibility from occlusion and truncation),
``SEQ/seqinfo.ini``, all through :mod:`sctmot.io`.

Example:
    >>> import tempfile
    >>> out = simulate_dataset(tempfile.mkdtemp(), "mini", seed=0, sequences=1, frames=3)
    >>> [p.name for p in out]
    ['SynthSwarm-mini-001']
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterable
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from sctmot.errors import SctmotError
from sctmot.io import MotTable, SeqInfo, write_gt, write_seqinfo
from sctmot.sim.presets import MAX_FRAMES, MAX_SEQUENCES, is_count, load_preset, sequence_name, sequence_rng
from sctmot.sim.render import Annotation, render_frame
from sctmot.sim.scene import Scene, make_scene, scene_summary


def annotations_table(per_frame: Iterable[list[Annotation]]) -> MotTable:
    """gt rows (``frame`` 1-based, ``id = uav + 1``, class 1, visibility) from per-frame annotations."""
    rows = [(f + 1, a.uav + 1, *a.box, a.vis) for f, anns in enumerate(per_frame) for a in anns]
    if not rows:
        return MotTable.empty()
    r = np.asarray(rows, dtype=np.float64)
    return MotTable.from_arrays(r[:, 0], r[:, 1], r[:, 2:6], np.ones(len(r)), np.ones(len(r)), r[:, 6])


def write_sequence(
    scene: Scene, seq_dir: str | Path, progress: tqdm | None = None, meta: dict[str, object] | None = None
) -> MotTable:
    """Render every frame of ``scene`` into ``seq_dir`` (MOTChallenge layout); returns the gt table.

    Besides the MOTChallenge files, ``SEQ/synthswarm.json`` records the scene's conditions
    (:func:`~sctmot.sim.scene.scene_summary`, plus ``meta``); MOT readers ignore it.
    """
    seq_dir = Path(seq_dir)
    img_dir = seq_dir / "img1"
    clear_frames(img_dir)
    params = [cv2.IMWRITE_JPEG_QUALITY, int(scene.jpeg_quality)]
    per_frame = []
    for f in range(scene.n_frames):
        img, anns = render_frame(scene, f)
        ok, buf = cv2.imencode(".jpg", img, params)
        if not ok:
            raise SctmotError(f"{img_dir}: JPEG encoding failed at frame {f + 1}")
        (img_dir / f"{f + 1:06d}.jpg").write_bytes(buf.tobytes())
        per_frame.append(anns)
        if progress is not None:
            progress.update(1)
    table = annotations_table(per_frame)
    write_gt(table, seq_dir / "gt" / "gt.txt")
    write_seqinfo(SeqInfo(seq_dir.name, scene.n_frames, scene.width, scene.height, scene.fps), seq_dir / "seqinfo.ini")
    summary = {**(meta or {}), **scene_summary(scene)}
    (seq_dir / "synthswarm.json").write_text(json.dumps(summary, indent=1) + "\n")
    return table


def clear_frames(img_dir: Path) -> None:
    """Create ``img_dir`` and delete frames (``NNNNNN.jpg``) a previous, longer run may have left there."""
    img_dir.mkdir(parents=True, exist_ok=True)
    for old in img_dir.glob("[0-9][0-9][0-9][0-9][0-9][0-9].jpg"):
        old.unlink()


def simulate_dataset(
    out: str | Path,
    preset: str = "mini",
    seed: int = 0,
    sequences: int | None = None,
    frames: int | None = None,
    size: tuple[int, int] | None = None,
    progress: bool = False,
    splits: tuple[str, ...] | None = None,
) -> list[Path]:
    """Generate a SynthSwarm dataset.

    Args:
        out: output root (``OUT/SEQ`` or ``OUT/<split>/SEQ``).
        preset: ``mini``, ``synthswarm``, ``paper`` or a YAML path (see :mod:`sctmot.sim.presets`).
        seed: dataset seed; the same seed gives identical files.
        sequences: sequences per split (overrides the preset).
        frames: frames per sequence (overrides the preset's range).
        size: ``(width, height)`` (overrides the preset).
        splits: render only these splits of a preset with splits (each sequence is drawn from ``(seed, split,
            index)``, so a split's clips are the same whether or not the others are rendered).
        progress: show a tqdm progress bar.

    Returns:
        The sequence folders written, in order.
    """
    cfg = load_preset(preset)
    if size is not None:  # the preset's checks again, on the new size
        if not isinstance(size, tuple | list) or len(size) != 2 or not all(is_count(v, 1 << 30) for v in size):
            raise SctmotError(f"size {size!r}: expected (width, height) in whole pixels")
        cfg = dataclasses.replace(cfg, scene=dataclasses.replace(cfg.scene, size=tuple(size)))
    for name, value, most in (("frames", frames, MAX_FRAMES), ("sequences", sequences, MAX_SEQUENCES)):
        if value is not None and not is_count(value, most):  # the arguments' names (the CLI checks its flags)
            raise SctmotError(f"{name} {value!r}: expected a whole number from 1 to {most}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SctmotError(f"seed {seed!r}: expected a whole number >= 0")
    if Path(out).exists() and not Path(out).is_dir():
        raise SctmotError(f"out {out}: exists and is not a folder")
    layout = cfg.layout(sequences)
    if splits is not None:
        unknown = sorted(set(splits) - set(layout))
        if unknown:
            raise SctmotError(f"preset {cfg.name!r} has no split(s) {unknown}; it has {sorted(layout)}")
        layout = {k: v for k, v in layout.items() if k in splits}
    out = Path(out)
    cv2.setNumThreads(1)
    scenes_lengths = {
        split: [
            frames or int(sequence_rng(seed, split, i).integers(cfg.scene.frames[0], cfg.scene.frames[1] + 1))
            for i in range(k)
        ]
        for split, k in layout.items()
    }
    total = sum(sum(v) for v in scenes_lengths.values())
    written: list[Path] = []
    with tqdm(total=total, unit="frame", desc=f"simulate {cfg.name}", disable=not progress) as bar:
        for split, k in layout.items():
            for i in range(k):
                rng = sequence_rng(seed, split, i)
                rng.integers(cfg.scene.frames[0], cfg.scene.frames[1] + 1)  # the length draw above
                scene = make_scene(cfg.scene, rng, index=i, n_frames=scenes_lengths[split][i])
                seq_dir = (out / split if split else out) / sequence_name(cfg.name, split, i)
                write_sequence(scene, seq_dir, bar, {"preset": cfg.name, "seed": seed, "split": split, "index": i})
                written.append(seq_dir)
    return written
