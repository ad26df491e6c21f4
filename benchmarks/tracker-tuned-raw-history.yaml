# benchmarks/tracker-tuned.yaml with smooth_history off (the predictor sees the raw detection centres).
high_thresh: 0.55
report_lost: 4
spatial:
  sigma: 0.8
smooth_history: false
