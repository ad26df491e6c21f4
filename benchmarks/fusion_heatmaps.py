"""The paper's Fig. 7: the detector's features after its fusion hook, raw / IMA / TG-STFF, on the same frames.

Each detector of ``--detectors`` (``NAME=WEIGHTS``; a fused file is fed the tracker's priors and RoI histories
online, as in ``sctmot track``) runs the whole pipeline (torch back-end: the hook must be visible) over each
``--at SEQ:FRAME``'s sequence up to that frame, and the stride-8 features the head read at that frame are drawn
(:mod:`sctmot.viz.heatmaps`): one PNG, a row per frame, the gt UAVs < 8 px outlined, and each fused map minus the
first detector's (the unfused reference). The table gives each map's
contrast, mean energy inside the gt boxes over the mean outside (small: boxes < 8 px; all: every gt box).

Usage:
    python benchmarks/fusion_heatmaps.py --seqs data/synthswarm/test \\
        --at SynthSwarm-test-003:110 --at SynthSwarm-test-006:130 --at SynthSwarm-test-008:100 \\
        --detectors none=detector-nano-synthswarm,ima=runs/fusion/detector-ima.safetensors,\\
tgstff=runs/fusion/detector-tgstff.safetensors --out runs/fusion/fig7.png --json runs/fusion/fig7.json
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from sctmot.io.frames import MotSequenceSource
from sctmot.io.mot import discover_sequences
from sctmot.io.report import Column, format_table, write_json
from sctmot.models.detector import Letterbox
from sctmot.pipeline import Pipeline, PipelineConfig
from sctmot.viz.heatmaps import FusedFeatures, box_contrast, energy_map, write_heatmap_sheet

SMALL_PX = 8.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seqs", required=True)
    ap.add_argument("--at", action="append", required=True, metavar="SEQ:FRAME")
    ap.add_argument("--detectors", required=True, help="NAME=WEIGHTS,... (the first is the column order's first).")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", required=True, help="The PNG.")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    seqs = {s.name: s for s in discover_sequences(args.seqs)}
    picks = [(name, int(f)) for name, _, f in (a.rpartition(":") for a in args.at)]
    detectors = dict(d.split("=", 1) for d in args.detectors.split(","))
    images, small_boxes, gt_boxes = [], [], []
    for name, f in picks:
        src = MotSequenceSource(seqs[name].path)
        images.append(next(img for i, img in src if i == f))
        gt = seqs[name].load_gt().at_frame(f)
        size = np.sqrt(np.prod(gt.boxes[:, 2:], axis=1))
        gt_boxes.append(gt.xyxy)
        small_boxes.append(gt.xyxy[size < SMALL_PX])
    maps: dict[str, list[np.ndarray]] = {}
    rows = []
    for label, weights in detectors.items():
        pipe = Pipeline(PipelineConfig(detector=weights, backend="torch", threads=args.threads))
        model = pipe.detector.model
        maps[label] = []
        with FusedFeatures(model) as rec:
            for (name, f), image, small, every in zip(picks, images, small_boxes, gt_boxes, strict=True):
                pipe.reset()
                for i, frame in MotSequenceSource(seqs[name].path):
                    pipe.step(frame, i)
                    if i == f:
                        break
                size = (image.shape[1], image.shape[0])
                e = energy_map(rec.last[0], Letterbox.fit(size, tuple(model.cfg.input_size)), size)
                maps[label].append(e)
                contrast = {"contrast_small": box_contrast(e, small), "contrast_all": box_contrast(e, every)}
                rows.append({"detector": label, "frame": f"{name}:{f}", "small": len(small), **contrast})
    cols = [Column("detector", width=8, fmt="", align="<"), Column("frame", width=24, fmt="", align="<"),
            Column("small", "UAVs < 8 px", 12, "d"), Column("contrast_small", "contrast < 8 px", 16, ".3f"),
            Column("contrast_all", "contrast all", 13, ".3f")]  # fmt: skip
    print(format_table(rows, cols))
    titles = [f"{n}:{f}" for n, f in picks]
    sheet = write_heatmap_sheet(images, maps, args.out, small_boxes, titles, reference=next(iter(detectors)))
    print(f"wrote {sheet}")
    if args.json:
        write_json(args.json, {"rows": rows, "detectors": detectors, "at": args.at, "stride": 8})


if __name__ == "__main__":
    main()
