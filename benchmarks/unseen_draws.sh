#!/usr/bin/env bash
# Table 7 on SynthSwarm draws nobody tuned on: for each seed of SEEDS, simulate the synthswarm preset with that seed
# (the test split is the one scored; train/val are written too, unused), then `sctmot bench pipeline` on its test
# split: the bundled detector once, every tracker on its output with its default settings. Seed 0 is the draw
# every default was chosen on; other seeds are the draws the issue's reviewers will run.
#
# Usage: benchmarks/unseen_draws.sh OUT [TRACKERS]
#   TRACKERS  default sctmot,sctmot+kalman,bytetrack,ocsort,hybridsort,botsort,rf-bytetrack,rf-ocsort
#   env SEEDS default "21 22 23";  DATA  default data (simulated roots go to DATA/synthswarm-s<seed>)
# Writes OUT/s<seed>/ (detections), OUT/bench-s<seed>.json and .log, and prints the summary
# (python benchmarks/unseen_draws_summary.py OUT).
set -euo pipefail
OUT=${1:?usage: benchmarks/unseen_draws.sh OUT [TRACKERS]}
TRACKERS=${2:-sctmot,sctmot+kalman,bytetrack,ocsort,hybridsort,botsort,rf-bytetrack,rf-ocsort}
DATA=${DATA:-data}
mkdir -p "$OUT"
for s in ${SEEDS:-21 22 23}; do
  root="$DATA/synthswarm-s$s"
  [ -d "$root/test" ] || sctmot simulate --out "$root" --preset synthswarm --seed "$s" > /dev/null 2>&1
  [ -f "$OUT/bench-s$s.json" ] || sctmot bench pipeline --data "$root/test" --out "$OUT/s$s" --trackers "$TRACKERS" \
    --set threads=1 --json "$OUT/bench-s$s.json" > "$OUT/bench-s$s.log" 2>&1
done
python "$(dirname "$0")/unseen_draws_summary.py" "$OUT"
