"""Why a detector misses UAVs: the NMS ceiling of a dataset and, with weights, what happened to each missed UAV.

For every dataset root: the NMS ceiling (recall of perfect boxes after class-agnostic NMS at ``--nms-iou``, the
same seeded computation as ``sctmot eval-detector``'s ``nms ceil`` row) over all annotated frames, from the gt only.
With ``--weights``: on ``--max-frames`` evenly spaced frames, each UAV >= 8 px the detector misses at the tracker's
low threshold (0.1, match IoU 0.5) is put in one class, by looking at the detector's boxes before NMS:

- ``nms-suppressed``: a box with score >= 0.1 and IoU >= 0.5 existed, NMS removed it;
- ``low-score``: a box with IoU >= 0.5 existed, but scored < 0.1;
- ``mislocalised``: the best box with score >= 0.1 overlaps it at IoU 0.2-0.5;
- ``no-box``: none of these.

Also the share of missed UAVs with another UAV's centre within one box size (``sqrt(w h)``): misses in clusters.

Usage: python benchmarks/detector_misses.py ROOT [ROOT ...] [--weights W] [--max-frames 200] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from sctmot.boxes import iou_matrix
from sctmot.eval.detection import FrameResult, matched_gt, run_detector, size_bin, summarize
from sctmot.io.mot import discover_sequences
from sctmot.models.detector.data import gt_xyxy
from sctmot.models.detector.weights import load_detector

CLASSES = ("found", "nms-suppressed", "low-score", "mislocalised", "no-box")


def ceiling(root: str, nms_iou: float) -> dict[str, float | int]:
    """NMS ceiling of every annotated frame's gt (UAVs >= 8 px and all): ``summarize``'s, without detections."""
    none = np.zeros((0, 4))
    frames = []
    for seq in discover_sequences(root):
        table = seq.load_gt()
        gts = [gt_xyxy(table.select(table.frame == f)) for f in np.unique(table.frame)]
        frames += [FrameResult(gt, none, none[:, 0]) for gt in gts]
    rep = summarize(frames, {}, nms_iou=nms_iou)
    return {"gt_ge8": rep.counts[">=8"], "ceiling_ge8": rep.nms_ceiling[">=8"], "ceiling_all": rep.nms_ceiling["all"]}


def classify_misses(root: str, weights: str, max_frames: int, low: float = 0.1) -> dict[str, float | int]:
    """Share of UAVs >= 8 px in each class of :data:`CLASSES` on ``max_frames`` frames."""
    seqs = discover_sequences(root)
    post = run_detector(load_detector(weights), seqs, progress=False, max_frames=max_frames)
    everything = load_detector(weights, nms_iou=1.0, conf_thresh=1e-3, max_det=5000, pre_nms=10**9)
    raw = run_detector(everything, seqs, progress=False, max_frames=max_frames)  # (same frames) every box, no NMS
    counts = dict.fromkeys(CLASSES, 0)
    clustered = []
    for a, b in zip(post, raw, strict=True):
        gt = a.gt
        if not len(gt):
            continue
        size = np.sqrt((gt[:, 2] - gt[:, 0]) * (gt[:, 3] - gt[:, 1]))
        found = matched_gt(a, low)
        iou = iou_matrix(b.boxes, gt) if len(b.boxes) else np.zeros((0, len(gt)))  # (D, G)
        centre = (gt[:, :2] + gt[:, 2:]) / 2
        dist = np.linalg.norm(centre[:, None] - centre[None], axis=-1) + np.eye(len(gt)) * 1e9  # (G, G)
        hi = b.scores >= low
        for j in np.flatnonzero(size_bin(size) >= 1):  # UAVs >= 8 px
            col = iou[:, j]
            if found[j]:
                k = "found"
            elif (col[hi] >= 0.5).any():
                k = "nms-suppressed"
            elif (col >= 0.5).any():
                k = "low-score"
            elif (col[hi] >= 0.2).any():
                k = "mislocalised"
            else:
                k = "no-box"
            counts[k] += 1
            if k != "found":
                clustered.append(dist[j].min() < size[j])
    total = max(sum(counts.values()), 1)
    return {
        "gt_ge8": total,
        **{k: v / total for k, v in counts.items()},
        "missed_in_cluster": float(np.mean(clustered)) if clustered else float("nan"),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("roots", nargs="+")
    ap.add_argument("--weights", default=None, help="detector weights (bundled name or path) for the miss classes")
    ap.add_argument("--max-frames", type=int, default=200)
    ap.add_argument("--nms-iou", type=float, default=0.1)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    torch.set_num_threads(1)
    out = {}
    for root in args.roots:
        row = {"ceiling": ceiling(root, args.nms_iou)}
        c = row["ceiling"]
        print(
            f"{root}: NMS@{args.nms_iou:g} ceiling >=8 px {c['ceiling_ge8']:.3f}, all {c['ceiling_all']:.3f}"
            f" ({c['gt_ge8']} UAVs >= 8 px)"
        )
        if args.weights:
            row["misses"] = m = classify_misses(root, args.weights, args.max_frames)
            print(
                "  "
                + "  ".join(f"{k} {m[k]:.3f}" for k in CLASSES)
                + f"  | missed with a neighbour within one size: {m['missed_in_cluster']:.2f}"
                + f" ({m['gt_ge8']} UAVs >= 8 px, {args.max_frames} frames)"
            )
        out[root] = row
    if args.json:
        args.json.write_text(json.dumps({"weights": args.weights, "nms_iou": args.nms_iou, "roots": out}, indent=2))


if __name__ == "__main__":
    main()
