# The online SCT-MOT pipeline (sctmot.pipeline.PipelineConfig): the defaults, written out.
# sctmot track SOURCE --config pipeline.yaml; `tracker:` holds sctmot.tracking.TrackerConfig fields (configs/tracker.yaml).
detector: detector-nano-synthswarm   # bundled weights (a path works too); fusion hook: the weights' own (identity)
input_size: null                     # the weights' own network input (704x416 for the bundled detector)
min_score: 0.05                      # detections below are dropped before tracking
threads: 0                           # CPU threads for the detector (0: one per core, in a passive pool)
fusion: null                         # the detector's fusion hook: none, tgstff, ima (null: the weights' own)
cmc:                                 # camera-motion compensation (sctmot.tracking.cmc.CMCConfig)
  method: sparse                     # none | sparse | ecc
  downscale: 4.0
  max_corners: 400
  quality: 0.001
  min_distance: 8
  box_margin: 0.5
  ransac_px: 1.5
  min_inliers: 8
  ecc_iterations: 50
  ecc_eps: 0.0001
  verify: true                       # keep an estimate only if it explains the frame better than none
appearance: appearance-synthswarm    # bundled appearance branch (M_A); null: motion only (--no-appearance)
tracker:
  predictor: smtp
  fallback: cv
  window: 16
  max_lost: 50
  high_thresh: 0.5
  low_thresh: 0.1
  new_track_thresh: 0.6
  min_similarity: 0.1
  low_iou: 0.2
  min_hits: 2
  smoothing: 0.3
  report_lost: 3
  smooth_history: true
  spatial:
    sigma: 0.6
    gate: 3.0
    recency: 0.5
    lost_growth: 0.05
    min_size: 4.0
  appearance_weight: 2.0
  posture_temperature: 0.1
  refind_similarity: 0.9
  refind_margin: 0.05
  refind_radius: 6.0
  association: spatial
backend: auto                        # auto (onnxruntime if the export extra is installed), torch, onnxruntime
overlap: true                        # detect frame t+1 in a second thread while frame t is tracked (same results)
