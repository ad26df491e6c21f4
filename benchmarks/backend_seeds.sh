#!/usr/bin/env bash
# The tracker back-end over several perturbation draws: `sctmot perturb` of the uavswarm-val gt with seeds
# SEEDS x presets easy/medium/hard, then `sctmot bench backend` on each, so that a difference between two
# rows (SMTP vs Kalman) can be read against the spread between draws; the summary is the mean per preset.
#
# Usage: benchmarks/backend_seeds.sh OUT [TRACKERS] [WEIGHTS]
#   TRACKERS  default sctmot,sctmot+kalman;  WEIGHTS  SMTP weights file (default: the bundled ones)
#   env SEEDS    default "0 1 2 3 4 5 6 7 8 9"
#       PRESETS  default "easy medium hard": perturb preset names or YAML files (e.g. benchmarks/perturb-jitter.yaml,
#                tagged by file stem)
#       GT       default ../shared/data/uavswarm/train
#       CONFIG   a TrackerConfig YAML or preset for the sctmot rows (default: the tracker's defaults)
# Writes OUT/det-<preset>-s<seed>/, OUT/bench-<preset>-s<seed>.json and prints the summary
# (python benchmarks/backend_seeds_summary.py OUT).
set -euo pipefail
OUT=${1:?usage: benchmarks/backend_seeds.sh OUT [TRACKERS] [WEIGHTS]}
TRACKERS=${2:-sctmot,sctmot+kalman}
WEIGHTS=${3:-}
GT=${GT:-../shared/data/uavswarm/train}
mkdir -p "$OUT"
for s in ${SEEDS:-0 1 2 3 4 5 6 7 8 9}; do
  for p in ${PRESETS:-easy medium hard}; do
    tag=$(basename "$p" .yaml)
    D="$OUT/det-$tag-s$s"
    [ -d "$D" ] || sctmot perturb --gt "$GT" --split uavswarm-val --preset "$p" --seed "$s" --out "$D" > /dev/null
    OMP_NUM_THREADS=1 sctmot bench backend --gt "$GT" --split uavswarm-val --detections "$D" --trackers "$TRACKERS" \
      ${WEIGHTS:+--weights "$WEIGHTS"} ${CONFIG:+--config "$CONFIG"} --json "$OUT/bench-$tag-s$s.json" \
      > "$OUT/bench-$tag-s$s.log" 2>&1
  done
done
python "$(dirname "$0")/backend_seeds_summary.py" "$OUT"
