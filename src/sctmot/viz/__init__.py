"""Figures and annotated frames: forecast arrows (:mod:`sctmot.viz.forecast`), preview sheets
(:mod:`sctmot.viz.preview`)."""
