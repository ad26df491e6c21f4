"""Detector evaluation on MOT-format sequences: COCO AP50 / AP50:95 (pycocotools) and recall per size bin.

Recall is measured at the tracker's confidence thresholds (a gt counts as found when a detection
with score >= threshold overlaps it with IoU >= 0.5, one-to-one greedy by score, per frame);
the size of a UAV is ``sqrt(w h)`` in original pixels, binned ``<8, 8-16, 16-32, >32``.

With the detector's NMS IoU given, :func:`summarize` also reports the **NMS ceiling**: the recall a
perfect detector (every gt box found exactly, scores in a seeded random order) keeps after that
NMS. In dense swarms touching UAVs overlap by more than the paper's NMS IoU of 0.1, so no detector
with that NMS can find them all; the ceiling says how much of a recall gap is the data's, not the model's.

Example:
    >>> import numpy as np
    >>> size_bin(np.array([4., 8., 20., 40.])).tolist()
    [0, 1, 2, 3]
"""

from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass, field

import numpy as np
import torch
from tqdm import tqdm

from sctmot.boxes import iou_matrix
from sctmot.io.mot import Sequence
from sctmot.models.detector.data import FrameIndex
from sctmot.models.detector.model import Detector

SIZE_BINS = ("<8", "8-16", "16-32", ">32")
_BIN_EDGES = np.array([8.0, 16.0, 32.0])


def size_bin(sizes: np.ndarray) -> np.ndarray:
    """Bin index 0..3 of ``sqrt(w h)`` sizes."""
    return np.searchsorted(_BIN_EDGES, sizes, side="right")


#: Contrast bins of a gt UAV against its surroundings (:func:`gt_contrast`): about the lowest quarter of the
#: SynthSwarm test split's UAVs is ``low`` (quartiles 0.083 / 0.156 / 0.217).
CONTRAST_BINS = ("low", "mid", "high")
_CONTRAST_EDGES = np.array([0.08, 0.16])


def gt_contrast(image: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """``(G,)`` contrast of each gt box ``(G, 4)`` xyxy in ``image`` (BGR or grey uint8): the absolute difference
    of the mean grey level inside the box and in a ring around it (half the box's ``sqrt(w h)`` wide, at least 2
    px), over 255. A box with no pixel inside the frame has contrast 0.

    Example:
        >>> img = np.zeros((20, 20), np.uint8); img[8:12, 8:12] = 255
        >>> gt_contrast(img, np.array([[8.0, 8.0, 12.0, 12.0]])).round(2).tolist()
        [1.0]
    """
    import cv2

    grey = (image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)).astype(np.float64)
    h, w = grey.shape
    out = np.zeros(len(gt))
    for k, (x1, y1, x2, y2) in enumerate(np.asarray(gt, np.float64).reshape(-1, 4)):
        m = max(2, round(0.5 * np.sqrt(max((x2 - x1) * (y2 - y1), 0.0))))
        a, b = int(np.clip(np.floor(x1), 0, w)), int(np.clip(np.floor(y1), 0, h))
        c, d = int(np.clip(np.ceil(x2), 0, w)), int(np.clip(np.ceil(y2), 0, h))
        if c <= a or d <= b:
            continue
        inner = grey[b:d, a:c]
        outer = grey[max(0, b - m) : min(h, d + m), max(0, a - m) : min(w, c + m)]
        ring = outer.size - inner.size
        if ring > 0:
            out[k] = abs(inner.mean() - (outer.sum() - inner.sum()) / ring) / 255.0
    return out


@dataclass
class FrameResult:
    """Ground truth and detections of one frame, corner boxes in original pixels; ``contrast`` (optional, ``(G,)``,
    :func:`gt_contrast`) adds recall by contrast bin to :func:`summarize`."""

    gt: np.ndarray
    boxes: np.ndarray
    scores: np.ndarray
    contrast: np.ndarray | None = None


@dataclass
class DetectorReport:
    """Aggregate figures; ``recall[thr][bin]`` with bins of :data:`SIZE_BINS` plus ``">=8"`` and ``"all"`` (and
    ``"contrast low"`` ... and ``"<8 contrast low"`` ... of :data:`CONTRAST_BINS` when every frame has contrasts).

    ``nms_ceiling[bin]`` (empty unless :func:`summarize` got ``nms_iou``) is the recall of perfect boxes after NMS.
    """

    ap50: float
    ap50_95: float
    recall: dict[str, dict[str, float]] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    frames: int = 0
    num_gt: int = 0
    nms_iou: float | None = None
    nms_ceiling: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {
            "AP50": self.ap50,
            "AP50:95": self.ap50_95,
            "recall": self.recall,
            "gt_per_bin": self.counts,
            "frames": self.frames,
            "num_gt": self.num_gt,
            **({"nms_iou": self.nms_iou, "nms_ceiling": self.nms_ceiling} if self.nms_iou is not None else {}),
        }


def matched_gt(res: FrameResult, thresh: float, iou: float = 0.5) -> np.ndarray:
    """``(G,)`` bool: gts found by a detection with score >= ``thresh`` (greedy one-to-one by score)."""
    found = np.zeros(len(res.gt), dtype=bool)
    keep = res.scores >= thresh
    boxes, scores = res.boxes[keep], res.scores[keep]
    if not len(boxes) or not len(res.gt):
        return found
    ious = iou_matrix(boxes[np.argsort(-scores)], res.gt)
    for row in ious:
        row = np.where(found, -1.0, row)
        j = int(row.argmax())
        if row[j] >= iou:
            found[j] = True
    return found


def nms_survivors(gt: np.ndarray, iou: float, rng: np.random.Generator) -> np.ndarray:
    """``(G,)`` bool: gt boxes kept when class-agnostic NMS at ``iou`` runs on the gt itself, random score order.

    Example:
        >>> gt = np.array([[0, 0, 10, 10.0], [2, 0, 12, 10], [40, 40, 50, 50]])  # the first two: IoU 0.67
        >>> int(nms_survivors(gt, 0.1, np.random.default_rng(0)).sum())
        2
    """
    if not len(gt):
        return np.zeros(0, dtype=bool)
    from sctmot.models.detector.postprocess import nms

    kept = nms(gt, 1.0 - rng.random(len(gt)), iou)  # scores in (0, 1]
    out = np.zeros(len(gt), dtype=bool)
    out[kept] = True
    return out


def coco_ap(results: list[FrameResult]) -> tuple[float, float]:
    """(AP50, AP50:95) over all frames with pycocotools, one class, ``maxDets=300``."""
    from pycocotools.coco import COCO
    from pycocotools.cocoeval import COCOeval

    images, anns, dets = [], [], []
    for i, r in enumerate(results):
        images.append({"id": i, "width": 1, "height": 1})
        for g in r.gt:
            w, h = g[2] - g[0], g[3] - g[1]
            anns.append(
                {
                    "id": len(anns) + 1,
                    "image_id": i,
                    "category_id": 1,
                    "bbox": [g[0], g[1], w, h],
                    "area": float(w * h),
                    "iscrowd": 0,
                }
            )
        for b, s in zip(r.boxes, r.scores, strict=True):
            dets.append(
                {"image_id": i, "category_id": 1, "bbox": [b[0], b[1], b[2] - b[0], b[3] - b[1]], "score": float(s)}
            )
    if not anns:
        return 0.0, 0.0
    if not dets:
        return 0.0, 0.0
    with contextlib.redirect_stdout(io.StringIO()):
        gt = COCO()
        gt.dataset = {"images": images, "annotations": anns, "categories": [{"id": 1, "name": "uav"}]}
        gt.createIndex()
        dt = gt.loadRes(dets)
        ev = COCOeval(gt, dt, "bbox")
        ev.params.maxDets = [1, 10, 300]
        ev.evaluate()
        ev.accumulate()
    prec = ev.eval["precision"][:, :, 0, 0, -1]  # (T iou thresholds, R recall points), area all, maxDets 300
    ap_per_iou = [float(p[p > -1].mean()) if (p > -1).any() else 0.0 for p in prec]
    return ap_per_iou[0], float(np.mean(ap_per_iou))


def summarize(
    results: list[FrameResult], thresholds: dict[str, float], nms_iou: float | None = None, seed: int = 0
) -> DetectorReport:
    """AP and per-bin recall at each named threshold (e.g. ``{"low": 0.1, "high": 0.5}``).

    Args:
        results: per-frame gt and detections.
        thresholds: name -> confidence threshold for the recall rows.
        nms_iou: the detector's NMS IoU; when given, also the NMS ceiling per bin (module docstring).
        seed: seed of the ceiling's random score order.
    """
    ap50, ap = coco_ap(results)
    gts = [r.gt for r in results if len(r.gt)]
    all_gt = np.concatenate(gts) if gts else np.zeros((0, 4))
    bins = size_bin(np.sqrt((all_gt[:, 2] - all_gt[:, 0]) * (all_gt[:, 3] - all_gt[:, 1])))
    groups = {name: bins == i for i, name in enumerate(SIZE_BINS)}
    groups[">=8"] = bins >= 1
    if results and all(r.contrast is not None for r in results):  # recall by contrast too, also among < 8 px
        cbin = np.searchsorted(_CONTRAST_EDGES, np.concatenate([r.contrast for r in results if len(r.gt)]), "right")
        for i, name in enumerate(CONTRAST_BINS):
            groups[f"contrast {name}"] = cbin == i
            groups[f"<8 contrast {name}"] = (cbin == i) & (bins == 0)
    groups["all"] = np.ones(len(bins), dtype=bool)
    recall = {}
    for tname, thr in thresholds.items():
        found = np.concatenate([matched_gt(r, thr) for r in results]) if results else np.zeros(0, bool)
        recall[f"{tname}@{thr:g}"] = {g: float(found[m].mean()) if m.any() else float("nan") for g, m in groups.items()}
    ceiling: dict[str, float] = {}
    if nms_iou is not None:
        rng = np.random.default_rng(seed)
        kept = np.concatenate([nms_survivors(r.gt, nms_iou, rng) for r in results]) if results else np.zeros(0, bool)
        ceiling = {g: float(kept[m].mean()) if m.any() else float("nan") for g, m in groups.items()}
    counts = {g: int(m.sum()) for g, m in groups.items()}
    return DetectorReport(ap50, ap, recall, counts, len(results), len(all_gt), nms_iou, ceiling)


def run_detector(
    model: Detector, seqs: list[Sequence], batch_size: int = 4, progress: bool = True, max_frames: int | None = None
) -> list[FrameResult]:
    """Detect on every annotated frame of ``seqs`` (every ``k``-th frame when ``max_frames`` caps the count)."""
    index = FrameIndex(seqs)
    order = np.arange(len(index))
    if max_frames is not None and len(order) > max_frames:
        order = np.linspace(0, len(index) - 1, max_frames).round().astype(int)
    results: list[FrameResult] = []
    model.eval()
    with torch.inference_mode():
        for start in tqdm(range(0, len(order), batch_size), desc="detect", disable=not progress, dynamic_ncols=True):
            chunk = [index.load(int(i)) for i in order[start : start + batch_size]]
            dets = model.detect([img for img, _ in chunk])
            for (_, gt), d in zip(chunk, dets, strict=True):
                results.append(FrameResult(gt, d.boxes.numpy().astype(np.float64), d.scores.numpy().astype(np.float64)))
    return results


def format_report(report: DetectorReport, sequences: int, input_size: tuple[int, int]) -> str:
    """The summary ``sctmot eval-detector`` prints: AP, then recall per size bin at each threshold and the NMS
    ceiling (when measured)."""
    from sctmot.io.report import Column, format_table

    groups = [*SIZE_BINS, ">=8", "all"]
    size = "x".join(map(str, input_size))
    cols = [Column("name", "recall", 14, "", "<")] + [Column(g, width=8, fmt=".3f") for g in groups]
    rows = [{"name": name, **row} for name, row in report.recall.items()]
    if report.nms_iou is not None:
        rows.append({"name": f"nms ceil@{report.nms_iou:g}", **report.nms_ceiling})
    table = format_table(rows, cols).splitlines()
    counts = "gt count      " + "".join(f"{report.counts[g]:>8d}" for g in groups)
    return "\n".join(
        [
            f"{sequences} sequences, {report.frames} frames, {report.num_gt} UAVs, input {size}",
            f"AP50 {report.ap50:.4f}   AP50:95 {report.ap50_95:.4f}",
            table[0],
            counts,
            *table[1:],
        ]
    )
