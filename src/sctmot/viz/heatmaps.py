"""Feature-map heatmaps of the detector after its fusion hook: raw, IMA and TG-STFF on the same frames (the paper's
Fig. 7).

The head reads the neck's features after the fusion hook (:class:`~sctmot.models.detector.Detector`, ``F'_t`` of
Eq. 17), so that is what is drawn: :class:`FusedFeatures` records the hook's output at one stride (8 by default,
where the smallest UAVs live), :func:`energy_map` turns it into a per-pixel energy on the original frame (L2 norm
over channels, bilinear from the feature grid, letterbox undone), and :func:`write_heatmap_sheet` draws frames x
detectors on one shared colour scale per frame, so columns compare. :func:`box_contrast` is the figure's number:
mean energy inside the given boxes over the mean outside them (how much the features single the UAVs out).

Example:
    >>> import numpy as np, torch
    >>> from sctmot.models.detector import Detector, DetectorConfig, Letterbox
    >>> model = Detector(DetectorConfig(input_size=(128, 64))).eval()
    >>> with FusedFeatures(model) as rec:
    ...     _ = model(torch.zeros(1, 3, 64, 128))
    >>> tuple(rec.last.shape[1:])  # (C, H/8, W/8)
    (96, 8, 16)
    >>> energy_map(rec.last[0], Letterbox.fit((256, 128), (128, 64)), (256, 128)).shape
    (128, 256)
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

if TYPE_CHECKING:
    from sctmot.models.detector import Detector, Letterbox

__all__ = ["FusedFeatures", "box_contrast", "energy_map", "write_heatmap_sheet"]


class FusedFeatures:
    """Records the features a detector's head receives (its fusion hook's output) at stride index ``level``.

    A context manager; ``last`` is the ``(B, C, H/s, W/s)`` map of the latest forward pass.

    Args:
        model: the detector (:class:`~sctmot.models.detector.Detector`).
        level: which stride of ``model.cfg.strides`` (0: the finest).
    """

    def __init__(self, model: Detector, level: int = 0) -> None:
        self.level = level
        self.stride = int(model.cfg.strides[level])
        self.last: torch.Tensor | None = None
        self._handle = model.fusion.register_forward_hook(self._keep)

    def _keep(self, module: Any, inputs: Any, output: list[torch.Tensor]) -> None:
        self.last = output[self.level].detach().float()

    def close(self) -> None:
        """Remove the hook."""
        self._handle.remove()

    def __enter__(self) -> FusedFeatures:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def energy_map(feature: torch.Tensor, letterbox: Letterbox, image_size: tuple[int, int]) -> np.ndarray:
    """``(H, W)`` float energy on the original frame of a ``(C, h, w)`` feature map of the letterboxed input.

    The L2 norm over channels per cell, bilinearly resized to the input canvas, the letterbox's padding cut off
    and the rest resized to ``image_size`` ``(W, H)``.
    """
    import cv2

    e = torch.linalg.vector_norm(feature, dim=0).cpu().numpy().astype(np.float32)  # (h, w)
    w_in, h_in = letterbox.size
    canvas = cv2.resize(e, (w_in, h_in), interpolation=cv2.INTER_LINEAR)
    (px, py), (w, h) = letterbox.pad, image_size
    inner = canvas[py : py + round(h * letterbox.scale), px : px + round(w * letterbox.scale)]
    return cv2.resize(inner, (w, h), interpolation=cv2.INTER_LINEAR)


def box_contrast(energy: np.ndarray, boxes: np.ndarray) -> float:
    """Mean of ``energy`` ``(H, W)`` inside the ``(N, 4)`` xyxy ``boxes`` over its mean outside them (NaN without
    boxes)."""
    inside = np.zeros(energy.shape, bool)
    h, w = energy.shape
    for x1, y1, x2, y2 in np.asarray(boxes, np.float64).reshape(-1, 4):
        c1, r1 = int(np.clip(np.floor(x1), 0, w)), int(np.clip(np.floor(y1), 0, h))
        c2, r2 = int(np.clip(np.ceil(x2), 0, w)), int(np.clip(np.ceil(y2), 0, h))
        inside[r1:r2, c1:c2] = True
    if not inside.any() or inside.all():
        return float("nan")
    return float(energy[inside].mean() / max(float(energy[~inside].mean()), 1e-12))


def write_heatmap_sheet(
    images: list[np.ndarray],
    maps: dict[str, list[np.ndarray]],
    path: str | Path,
    boxes: list[np.ndarray] | None = None,
    titles: list[str] | None = None,
    reference: str | None = None,
) -> Path:
    """One PNG: a row per frame, the frame (``boxes`` outlined) then each detector's energy map over it.

    The maps of a row share one colour scale (1st to 99.5th percentile: the letterbox edges' strong responses
    would flatten everything else); with ``reference``, one more column per other detector shows its map minus the
    reference's (blue: less, red: more energy; symmetric scale per row), which is where a fusion changes the
    features.

    Args:
        images: ``(H, W, 3)`` BGR frames.
        maps: detector name -> one :func:`energy_map` per frame.
        path: the PNG.
        boxes: per frame, ``(N, 4)`` xyxy boxes to outline (e.g. the gt's smallest UAVs).
        titles: per frame, a label for its row.
        reference: a name of ``maps`` to draw differences to.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    names = list(maps)
    diffs = [n for n in names if reference is not None and n != reference]
    rows, cols = len(images), 1 + len(names) + len(diffs)
    h, w = images[0].shape[:2]
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.2 * h / w * rows + 0.4), squeeze=False)
    for r, image in enumerate(images):
        grey = image[..., ::-1].mean(-1)
        stack = np.stack([maps[n][r] for n in names])
        lo, hi = np.percentile(stack, [1.0, 99.5])  # one scale per row
        outline = [] if boxes is None else np.asarray(boxes[r]).reshape(-1, 4)
        axes[r, 0].imshow(image[..., ::-1])
        for x1, y1, x2, y2 in outline:
            axes[r, 0].add_patch(Rectangle((x1 - 2, y1 - 2), x2 - x1 + 4, y2 - y1 + 4, fill=False, ec="lime", lw=0.8))
        axes[r, 0].set_ylabel(titles[r] if titles else f"frame {r + 1}", fontsize=8)
        for c, m in enumerate(stack, start=1):
            axes[r, c].imshow(grey, cmap="gray")
            axes[r, c].imshow(m, cmap="inferno", vmin=lo, vmax=hi, alpha=0.7)
        delta = [maps[n][r] - maps[reference][r] for n in diffs]
        span = max((float(np.percentile(np.abs(d), 99.5)) for d in delta), default=1.0) or 1.0
        for c, d in enumerate(delta, start=1 + len(names)):
            axes[r, c].imshow(d, cmap="coolwarm", vmin=-span, vmax=span)
            for x1, y1, x2, y2 in outline:
                axes[r, c].add_patch(Rectangle((x1 - 2, y1 - 2), x2 - x1 + 4, y2 - y1 + 4, fill=False, ec="k", lw=0.5))
    for c, name in enumerate(["frame", *names, *(f"{n} - {reference}" for n in diffs)]):
        axes[0, c].set_title(name, fontsize=9)
    for ax in axes.ravel():
        ax.set_xticks([])
        ax.set_yticks([])
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
