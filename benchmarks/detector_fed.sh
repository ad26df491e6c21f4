#!/usr/bin/env bash
# The tracker on detector output instead of perturbed gt: the bundled detector over the SynthSwarm test split and
# over the uavswarm-val trajectories replayed as video, then `sctmot bench backend` (sctmot, sctmot+kalman,
# ByteTrack) once per SMTP weights file, so the rows differ only in the SMTP weights.
#
# Usage: benchmarks/detector_fed.sh OUT [WEIGHTS ...]
#   WEIGHTS  SMTP weights files (default: none given = the tracker's bundled weights)
#   env SYNTH (default data/synthswarm: `sctmot simulate --preset synthswarm --out data/synthswarm --seed 0`),
#       GT (default ../shared/data/uavswarm/train)
# Writes OUT/{synth-test,replay-val}/det/, OUT/<set>/bench-<weights stem>.json and prints one line per row.
set -euo pipefail
OUT=${1:?usage: benchmarks/detector_fed.sh OUT [WEIGHTS ...]}
shift
SYNTH=${SYNTH:-data/synthswarm}
GT=${GT:-../shared/data/uavswarm/train}
command -v sctmot > /dev/null || { echo "detector_fed.sh: sctmot is not on PATH (activate the venv)" >&2; exit 2; }
[ -d "$SYNTH/test" ] || { echo "detector_fed.sh: $SYNTH/test not found (run sctmot simulate first)" >&2; exit 2; }
mkdir -p "$OUT"
[ -d "$OUT/replay-val/gt" ] || sctmot simulate --replay "$GT" --split uavswarm-val --out "$OUT/replay-val/gt" \
  > "$OUT/replay.log" 2>&1
declare -A ROOT=([synth-test]="$SYNTH/test" [replay-val]="$OUT/replay-val/gt")
for set in synth-test replay-val; do
  D="$OUT/$set/det"
  [ -d "$D" ] || sctmot detect --seqs "${ROOT[$set]}" --out "$D" > "$OUT/$set-detect.log" 2>&1
done
for w in "${@:-}"; do
  tag=$(basename "${w:-bundled}" .safetensors)
  for set in synth-test replay-val; do
    OMP_NUM_THREADS=1 sctmot bench backend --gt "${ROOT[$set]}" --detections "$OUT/$set/det" \
      --trackers sctmot,sctmot+kalman,bytetrack ${w:+--weights "$w"} --json "$OUT/$set/bench-$tag.json" \
      2> "$OUT/$set/bench-$tag.log" | grep '^| [a-z]' | grep -v '^| tracker ' | sed "s/^/$set $tag /"
  done
done
