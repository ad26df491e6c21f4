"""Where the detector's misses are: AP50 and recall at other NMS IoUs and other match IoUs.

Runs the detector on evenly spaced frames of a MOT root once per NMS IoU and prints AP50, AP50:95
and recall (score >= 0.1) per size bin, matched at IoU 0.5, 0.3 and 0.1. A gt found only at a
looser match IoU is a localisation miss; one not found even at 0.1 has no box at all.

Usage: python benchmarks/detector_nms_sweep.py DATA_ROOT [--weights NAME] [--frames 120] [--json OUT]
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from sctmot.eval.detection import SIZE_BINS, coco_ap, matched_gt, run_detector, size_bin
from sctmot.io import discover_sequences
from sctmot.models.detector.weights import load_detector


def recall(results, match_iou: float, thresh: float = 0.1) -> dict[str, float]:
    found = np.concatenate([matched_gt(r, thresh, match_iou) for r in results])
    wh = np.concatenate([r.gt[:, 2:4] - r.gt[:, :2] for r in results])
    bins = size_bin(np.sqrt(wh[:, 0] * wh[:, 1]))
    out = {
        name: float(found[bins == k].mean()) if (bins == k).any() else float("nan") for k, name in enumerate(SIZE_BINS)
    }
    out[">=8"] = float(found[bins >= 1].mean())
    out["all"] = float(found.mean())
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data")
    ap.add_argument("--weights", default="detector-nano-synthswarm")
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--nms", default="0.1,0.3,0.5")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    torch.set_num_threads(1)
    model = load_detector(args.weights)
    seqs = discover_sequences(args.data)
    rows = []
    print("| NMS IoU | match IoU | AP50 | AP50:95 | recall >= 8 px | recall all | <8 | 8-16 | 16-32 | >32 |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for nms in (float(x) for x in args.nms.split(",")):
        model.cfg.nms_iou = nms
        results = run_detector(model, seqs, max_frames=args.frames, progress=False)
        ap50, ap5095 = coco_ap(results)
        for match in (0.5, 0.3, 0.1):
            rec = recall(results, match)
            rows.append({"nms_iou": nms, "match_iou": match, "AP50": ap50, "AP50:95": ap5095, "recall": rec})
            bins = " | ".join(f"{rec[b]:.3f}" for b in SIZE_BINS)
            print(f"| {nms} | {match} | {ap50:.3f} | {ap5095:.3f} | {rec['>=8']:.3f} | {rec['all']:.3f} | {bins} |")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"weights": args.weights, "data": args.data, "frames": args.frames, "rows": rows}, fh, indent=1)


if __name__ == "__main__":
    main()
