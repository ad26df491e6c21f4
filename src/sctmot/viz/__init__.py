"""Figures and annotated frames: forecast arrows (:mod:`sctmot.viz.forecast`), preview sheets
(:mod:`sctmot.viz.preview`), the fusion's feature heatmaps (:mod:`sctmot.viz.heatmaps`, the paper's Fig. 7)."""
