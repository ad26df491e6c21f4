# The tracker defaults with sctmot's tuned point (`sctmot bench backend ... --tune-on`, searched on 6 uavswarm-train
# sequences: runs/tune-sctmot-s06.json in BENCHMARKS.md "Tracking back-end"), for `benchmarks/backend_seeds.sh`.
high_thresh: 0.55
report_lost: 4
spatial:
  sigma: 0.45
