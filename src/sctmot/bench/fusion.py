"""The fusion ablation (paper Tables 5-6): the whole online pipeline with each detector (none / IMA / TG-STFF),
detection recall by UAV size and contrast, and tracking scores on the same sequences.

A detector whose weights name a fusion is fed the tracker's priors and the tracklets' RoI histories online
(:mod:`sctmot.models.fusion.history`); every row runs on the torch back-end (a fused detector runs only there),
with the pipeline's defaults (appearance branch, CMC) and ``overrides`` (e.g. ``tracker.association=iou``: the
general IoU base). The detections each frame gave the tracker are scored against the gt: recall at the tracker's
low (``R``) and high (``H``) thresholds per ``sqrt(w h)`` bin and for low-contrast UAVs
(:func:`~sctmot.eval.detection.gt_contrast` < 0.08), AP50; the tracks with HOTA (DetA, AssA) / IDF1 / MOTA / IDSW.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

from sctmot.config import with_overrides
from sctmot.eval.detection import FrameResult, gt_contrast, summarize
from sctmot.eval.mot_metrics import evaluate_tables
from sctmot.io.mot import MotTable, Sequence
from sctmot.io.report import Column
from sctmot.models.detector.data import gt_xyxy
from sctmot.pipeline import Pipeline, PipelineConfig

__all__ = ["FUSION_COLUMNS", "fusion_row"]

SIZE_KEYS = ("<8", "8-16", "16-32", "all")
LOW_CONTRAST = ("contrast low", "<8 contrast low")

#: The table's columns (:func:`sctmot.io.report.format_table`).
FUSION_COLUMNS = [
    Column("detector", "detector", 30, "", "<"), Column("AP50", "AP50", 6),
    *(Column(f"R{b}", f"R{b}", 8) for b in SIZE_KEYS),
    *(Column(f"H{b}", f"high R{b}", 10) for b in ("<8", "all")),
    *(Column(f"{t}{b}", f"{'high ' if t == 'H' else ''}R {b}", 23) for t in "RH" for b in LOW_CONTRAST),
    *(Column(k, k, 6, "d" if k == "IDSW" else ".2f") for k in ("HOTA", "DetA", "AssA", "IDF1", "MOTA", "IDSW")),
]  # fmt: skip


def fusion_row(detector: str, seqs: list[Sequence], overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """One row of the ablation: ``detector`` (weights) in the whole pipeline over ``seqs`` (with images and gt).

    Args:
        detector: the detector's weights (a path or a bundled name).
        seqs: the scored sequences.
        overrides: :class:`~sctmot.pipeline.PipelineConfig` fields (dotted) for this row.
    """
    cfg = with_overrides(PipelineConfig(), dict(overrides or {}))
    pipe = Pipeline(replace(cfg, detector=detector, backend="torch"))
    gts = {s.name: (s.load_gt(), s.info) for s in seqs}
    frames, tracks = [], {}
    for s in seqs:
        gt = gts[s.name][0]
        parts = []
        for out, image in pipe.frames(s.path):
            d, g = out.detections, gt_xyxy(gt.at_frame(out.frame))
            frames.append(FrameResult(g, d[:, :4], d[:, 4], gt_contrast(image, g)))
            parts.append(out.table())
        tracks[s.name] = MotTable.concat(parts) if parts else MotTable.empty()
    hi, lo = pipe.tracker.config.high_thresh, pipe.tracker.config.low_thresh
    rep = summarize(frames, {"low": lo, "high": hi})
    sc = evaluate_tables(gts, tracks)["combined"]
    low, high = rep.recall[f"low@{lo:g}"], rep.recall[f"high@{hi:g}"]
    return {"detector": Path(detector).stem, "AP50": 100 * rep.ap50,
            **{f"R{b}": 100 * low[b] for b in SIZE_KEYS}, **{f"H{b}": 100 * high[b] for b in ("<8", "all")},
            **{f"R{b}": 100 * low[b] for b in LOW_CONTRAST}, **{f"H{b}": 100 * high[b] for b in LOW_CONTRAST},
            **{k: sc[k] for k in ("HOTA", "DetA", "AssA", "IDF1", "MOTA", "IDSW")}}  # fmt: skip
