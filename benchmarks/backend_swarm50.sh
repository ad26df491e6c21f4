#!/usr/bin/env bash
# Back-end time at 50 UAVs (issue #5's "swarms up to 50 UAVs"): two 640x384 SynthSwarm clips with 50
# UAVs each (benchmarks/sim-swarm50.yaml), perturbed gt (medium), then `sctmot bench backend` with
# sctmot (SMTP, one batched forward per frame), sctmot+kalman and ByteTrack in one process.
#
# Usage: benchmarks/backend_swarm50.sh [OUT] [WEIGHTS]   (default OUT: runs/swarm50; writes OUT/bench.json;
#        WEIGHTS: SMTP weights for the sctmot row, default the tracker's bundled ones)
set -euo pipefail
OUT=${1:-runs/swarm50}
WEIGHTS=${2:-}
mkdir -p "$OUT"
OMP_NUM_THREADS=1 sctmot simulate --preset benchmarks/sim-swarm50.yaml --out "$OUT/gt" --seed 0 > "$OUT/simulate.log" 2>&1
sctmot perturb --gt "$OUT/gt" --preset medium --seed 0 --out "$OUT/det-medium" > "$OUT/perturb.log" 2>&1
OMP_NUM_THREADS=1 sctmot bench backend --gt "$OUT/gt" --detections "$OUT/det-medium" \
  --trackers sctmot,sctmot+kalman,bytetrack,rf-bytetrack ${WEIGHTS:+--weights "$WEIGHTS"} --json "$OUT/bench.json" \
  2> "$OUT/bench.log"
