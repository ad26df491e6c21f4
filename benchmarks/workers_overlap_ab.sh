#!/usr/bin/env bash
# Alternated wall-clock runs of `sctmot track CLIPS --workers 2` with the pipeline's detection overlap on (default)
# and off (--set overlap=false), and of one worker (overlap on), ROUNDS times; prints one line per run.
# CLIPS: the clips benchmarks/track_workers.py simulates (default runs/bench/track-workers-clips/test).
# Usage: bash benchmarks/workers_overlap_ab.sh [CLIPS] [ROUNDS]
set -euo pipefail
clips=${1:-runs/bench/track-workers-clips/test}
rounds=${2:-3}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
run() {  # label, then sctmot track's extra arguments
  local label=$1 s e
  shift
  s=$(date +%s.%N)
  TQDM_DISABLE=1 sctmot track "$clips" --out "$out/$label" "$@" >/dev/null
  e=$(date +%s.%N)
  printf '%s %.1f s\n' "$label" "$(echo "$e - $s" | bc)"
}
for r in $(seq "$rounds"); do
  echo "round $r"
  run two-workers-overlap --workers 2
  run two-workers-serial --workers 2 --set overlap=false
  run one-worker
done
for f in "$out"/one-worker/*.txt; do
  for label in two-workers-overlap two-workers-serial; do
    cmp -s "$f" "$out/$label/$(basename "$f")" || echo "differs: $label/$(basename "$f")"
  done
done
