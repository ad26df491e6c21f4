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

import json
from collections.abc import Iterable
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from sctmot.errors import SctmotError
from sctmot.io import MotTable, SeqInfo, discover_sequences, read_gt, write_gt, write_seqinfo
from sctmot.sim.presets import load_preset, sequence_name, sequence_rng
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


def parse_size(text: str) -> tuple[int, int]:
    """``"640x384"`` -> ``(640, 384)``; sizes must be positive multiples of 2."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise SctmotError(f"--size {text!r}: expected WIDTHxHEIGHT, e.g. 640x384") from None
    if w < 32 or h < 32 or w % 2 or h % 2:
        raise SctmotError(f"--size {text!r}: width and height must be even and >= 32")
    return w, h


def simulate_dataset(
    out: str | Path,
    preset: str = "mini",
    seed: int = 0,
    sequences: int | None = None,
    frames: int | None = None,
    size: tuple[int, int] | None = None,
    preview: bool = False,
    progress: bool = False,
) -> list[Path]:
    """Generate a SynthSwarm dataset.

    Args:
        out: output root (``OUT/SEQ`` or ``OUT/<split>/SEQ``).
        preset: ``mini``, ``synthswarm``, ``paper`` or a YAML path (see :mod:`sctmot.sim.presets`).
        seed: dataset seed; the same seed gives identical files.
        sequences: sequences per split (overrides the preset).
        frames: frames per sequence (overrides the preset's range).
        size: ``(width, height)`` (overrides the preset).
        preview: also write ``OUT/preview.png`` (a contact sheet with gt boxes and ids).
        progress: show a tqdm progress bar.

    Returns:
        The sequence folders written, in order.
    """
    cfg = load_preset(preset)
    if size is not None:
        cfg.scene.size = tuple(size)
    if frames is not None and frames < 1:
        raise SctmotError(f"--frames must be >= 1, got {frames}")
    if sequences is not None and sequences < 1:
        raise SctmotError(f"--sequences must be >= 1, got {sequences}")
    layout = cfg.layout(sequences)
    out = Path(out)
    cv2.setNumThreads(1)
    scenes_lengths = {
        split: [frames or int(sequence_rng(seed, split, i).integers(cfg.scene.frames[0], cfg.scene.frames[1] + 1))
                for i in range(k)]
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
    if preview:
        write_preview(written, out / "preview.png")
    return written


def write_preview(seq_dirs: list[Path], path: str | Path, tiles: int = 6, tile_width: int = 480) -> Path:
    """Contact sheet of frames with gt boxes and ids, each with a 4x inset of its largest UAV.

    Tiles are taken from up to ``tiles`` sequences (several frames each when there are fewer sequences);
    each shows the frame, within its slice of the sequence, where the largest UAV is largest.
    """
    seqs = [s for d in seq_dirs for s in discover_sequences(d)]
    if not seqs:
        raise SctmotError("preview: no sequence to show")
    picks = []
    per_seq = max(1, int(np.ceil(tiles / len(seqs))))
    for s in seqs:
        gt = read_gt(s.gt_path)
        n = s.info.seq_length
        for j in range(per_seq):
            # in each of per_seq equal time slices, the frame whose largest UAV is largest (the inset shows it)
            lo, hi = 1 + j * n // per_seq, max(1 + j * n // per_seq, (j + 1) * n // per_seq)
            m = (gt.frame >= lo) & (gt.frame <= hi)
            if m.any():
                area = gt.boxes[m, 2] * gt.boxes[m, 3]
                picks.append((s, int(gt.frame[m][np.argmax(area)])))
            else:
                picks.append((s, (lo + hi) // 2))
    picks = picks[:tiles]
    images = [_preview_tile(s, f, tile_width) for s, f in picks]
    cols = min(3, len(images))
    rows = int(np.ceil(len(images) / cols))
    th = max(im.shape[0] for im in images)
    sheet = np.full((rows * th, cols * tile_width, 3), 255, np.uint8)
    for k, im in enumerate(images):
        r, c = divmod(k, cols)
        sheet[r * th : r * th + im.shape[0], c * tile_width : c * tile_width + im.shape[1]] = im
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), sheet, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    return path


def _preview_tile(seq, frame: int, tile_width: int) -> np.ndarray:
    img = cv2.imread(str(seq.image_path(frame)))
    if img is None:
        raise SctmotError(f"{seq.image_path(frame)}: cannot read image")
    gt = read_gt(seq.gt_path).at_frame(frame)
    scale = tile_width / img.shape[1]
    inset = None
    if len(gt):
        k = int(np.argmax(gt.boxes[:, 2] * gt.boxes[:, 3]))
        x, y, w, h = gt.boxes[k]
        side = int(max(w, h) * 1.6) + 8
        cx, cy = int(x + w / 2), int(y + h / 2)
        crop = cv2.copyMakeBorder(img, side, side, side, side, cv2.BORDER_CONSTANT, value=(128, 128, 128))[
            cy - side // 2 + side : cy + side - side // 2 + side, cx - side // 2 + side : cx + side - side // 2 + side]
        inset = cv2.resize(crop, (tile_width // 4, tile_width // 4), interpolation=cv2.INTER_NEAREST)
    out = cv2.resize(img, (tile_width, int(round(img.shape[0] * scale))), interpolation=cv2.INTER_AREA)
    for (x, y, w, h), i in zip(gt.boxes.tolist(), gt.ids.tolist(), strict=True):
        p1 = (int(x * scale), int(y * scale))
        p2 = (int((x + w) * scale), int((y + h) * scale))
        cv2.rectangle(out, p1, p2, (0, 200, 0), 1)
        cv2.putText(out, str(i), (p1[0], max(8, p1[1] - 2)), cv2.FONT_HERSHEY_PLAIN, 0.7, (0, 120, 255), 1)
    if inset is not None:
        cv2.rectangle(inset, (0, 0), (inset.shape[1] - 1, inset.shape[0] - 1), (255, 255, 255), 1)
        out[: inset.shape[0], -inset.shape[1] :] = inset
    cv2.putText(out, f"{seq.name} #{frame}", (4, out.shape[0] - 6), cv2.FONT_HERSHEY_PLAIN, 0.9, (255, 255, 255), 1)
    return out
