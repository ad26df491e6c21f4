"""The preview sheet of a simulated dataset: frames with their gt boxes and ids (``sctmot simulate --preview``).

Example:
    >>> import tempfile, pathlib
    >>> from sctmot.sim import simulate_dataset
    >>> root = pathlib.Path(tempfile.mkdtemp())
    >>> seqs = simulate_dataset(root, "mini", sequences=1, frames=2)
    >>> write_preview(seqs, root / "preview.png", tiles=1).is_file()
    True
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from sctmot.errors import SctmotError
from sctmot.io import discover_sequences, read_gt

__all__ = ["write_preview", "write_sheet"]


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
    return write_sheet([_preview_tile(s, f, tile_width) for s, f in picks], path, tile_width)


def write_sheet(images: list[np.ndarray], path: str | Path, tile_width: int = 480, cols: int = 3) -> Path:
    """A PNG contact sheet of ``images`` (BGR), ``cols`` per row, each resized to ``tile_width`` wide."""
    if not images:
        raise SctmotError(f"{path}: no image for the contact sheet")
    tiles = [
        im if im.shape[1] == tile_width
        else cv2.resize(im, (tile_width, round(im.shape[0] * tile_width / im.shape[1])), interpolation=cv2.INTER_AREA)
        for im in images
    ]  # fmt: skip
    cols = min(cols, len(tiles))
    rows = int(np.ceil(len(tiles) / cols))
    th = max(im.shape[0] for im in tiles)
    sheet = np.full((rows * th, cols * tile_width, 3), 255, np.uint8)
    for k, im in enumerate(tiles):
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
            cy - side // 2 + side : cy + side - side // 2 + side, cx - side // 2 + side : cx + side - side // 2 + side
        ]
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
