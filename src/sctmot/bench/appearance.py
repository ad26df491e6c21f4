"""What the appearance branch costs next to the detector, measured in one process on the same frames.

Per UAV count n (5 / 20 / 50 by default) and frame: the detector's :meth:`~sctmot.models.detector.Detector.detect`
(letterbox, network, NMS) and the branch's :meth:`~sctmot.models.appearance.AppearanceBranch.embed` of n boxes
(crops + trunk + part pooling, on its own ``threads``: 1 by default), each the median of repeats; the ratio of the
two is the share the issue bounds (<= 15 % at 20 UAVs). The other reading of the paper, appearance from the
detector's own maps, is timed too as a lower bound of its cost: RoI-Align of the n boxes on the stride-8 neck map
(``crop / 4`` cells a side) and the same part pooling on top (no trunk; a discriminative head there would add its
own layers).

Boxes are n random 10-30 px boxes inside the frame (the cost does not depend on where they are).

Example::

    sctmot bench appearance --data data/synthswarm/test --json runs/appearance-cost.json
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from sctmot.bench.timer import median_time

__all__ = ["bench_appearance", "format_cost"]


def random_boxes(n: int, size: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """``(n, 4)`` xyxy boxes of 10-30 px inside a ``(W, H)`` frame."""
    wh = rng.uniform(10, 30, (n, 2))
    xy = rng.uniform(0, 1, (n, 2)) * (np.array(size) - wh)
    return np.concatenate([xy, xy + wh], 1)


def bench_appearance(
    detector: Any,
    branch: Any,
    frames: Sequence[np.ndarray],
    counts: Sequence[int] = (5, 20, 50),
    repeats: int = 20,
) -> list[dict[str, Any]]:
    """One row per UAV count: ``detector_ms``, ``appearance_ms``, ``share`` (appearance / detector) and
    ``feature_map_ms`` (the detector-map reading's lower bound), medians over ``repeats`` calls cycling ``frames``."""
    from torchvision.ops import roi_align

    rng = np.random.default_rng(0)
    it = [0]

    def frame() -> np.ndarray:
        it[0] += 1
        return frames[it[0] % len(frames)]

    with torch.inference_mode():
        det_ms = 1000 * median_time(lambda: detector.detect(frame()), repeats, warmup=3)
        img = frames[0]
        size = (img.shape[1], img.shape[0])
        model = detector.model if hasattr(detector, "model") else detector
        x = torch.from_numpy(np.ascontiguousarray(img[None, :, :, ::-1])).permute(0, 3, 1, 2).float()
        fine = model.features(x)[0]  # (1, C, H/8, W/8): the stride-8 neck map
        cells = max(branch.config.crop // 4, 2)
        head = torch.nn.Conv2d(fine.shape[1], branch.config.parts, 1)
        proj = torch.randn(branch.config.parts, fine.shape[1], branch.config.dim)
        rows = []
        for n in counts:
            boxes = random_boxes(n, size, rng)
            app_ms = 1000 * median_time(lambda b=boxes: branch.embed(frame(), b), repeats, warmup=3)
            rois = [torch.as_tensor(boxes, dtype=torch.float32)]

            def from_map(r=rois) -> torch.Tensor:
                f = roi_align(fine, r, (cells, cells), 1 / 8, 2, True)  # (n, C, cells, cells)
                att = head(f).flatten(2).softmax(-1)  # (n, parts, cells^2)
                return torch.einsum("nph,nch,pcd->npd", att, f.flatten(2), proj)

            map_ms = 1000 * median_time(from_map, repeats, warmup=3)
            rows.append({"uavs": n, "detector_ms": det_ms, "appearance_ms": app_ms, "share": app_ms / det_ms,
                         "feature_map_ms": map_ms, "detector_threads": torch.get_num_threads(),
                         "appearance_threads": branch.threads or torch.get_num_threads()})  # fmt: skip
    return rows


def format_cost(rows: list[dict[str, Any]], markdown: bool = False) -> str:
    """The rows of :func:`bench_appearance` as a table."""
    from sctmot.io.report import Column, format_table

    cols = [
        Column("uavs", "UAVs", 5, "d"),
        Column("detector_ms", "detector ms", 12, ".2f"),
        Column("appearance_ms", "appearance ms", 14, ".2f"),
        Column("share", "share of detector", 18, ".1%"),
        Column("feature_map_ms", "from detector map ms", 21, ".2f"),
        Column("detector_threads", "det threads", 12, "d"),
        Column("appearance_threads", "app threads", 12, "d"),
    ]
    return format_table(rows, cols, markdown)
