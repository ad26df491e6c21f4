# SCT-MOT online tracker (sctmot.tracking.TrackerConfig): the defaults, written out.
# Paper Sec. III-E / IV-B: T' = 16 sliding window, high/low confidence split, M_F = M_A * M_S.
# The remaining values were chosen on perturbed uavswarm-train gt (presets easy/medium/hard),
# never on the uavswarm-val sequences the benchmark reports.
predictor: smtp        # tracklets with T = 8 frames of history; shorter ones use the fallback
fallback: cv
window: 16             # T'
max_lost: 50           # lost-track buffer (frames)
high_thresh: 0.5
low_thresh: 0.1
new_track_thresh: 0.6
min_similarity: 0.1
low_iou: 0.2
min_hits: 2
smoothing: 0.3
report_lost: 3
smooth_history: true  # the predictor sees the smoothed centres
spatial:
  sigma: 0.6          # M_S width in box sizes
  gate: 3.0
  recency: 0.5
  lost_growth: 0.05
  min_size: 4.0
appearance_weight: 2.0      # M_F = M_A^w * M_S (w = 1: Eq. 24 as written); only with appearance embeddings
posture_temperature: 0.1    # the pipeline copies the appearance weights' own
refind_similarity: 0.9      # M_A that re-finds a lost tracklet beyond M_S's gate (0: off)
refind_margin: 0.05         # ... by this much over the detection's M_A to every other tracklet
refind_radius: 6.0          # re-find reach in box sizes, x sqrt(1 + frames lost)
association: spatial        # M_S: spatial (SCT-MOT) or iou (the general IoU base of the fusion ablation)
