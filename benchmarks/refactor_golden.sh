#!/usr/bin/env bash
# Write the outputs of a fixed set of sctmot commands to OUT, so two commits can be compared with
# benchmarks/refactor_compare.py (a refactor must change no number).
#
# Usage: benchmarks/refactor_golden.sh OUT [UAVSWARM_GT_ROOT]
#   Run it once per commit (e.g. from a `git worktree` with PYTHONPATH=<worktree>/src), then
#   python benchmarks/refactor_compare.py OUT_BEFORE OUT_AFTER
# Covers: forecast (registered names, NAME@T, NAME=PATH), perturb (presets and a YAML), track (SMTP, Kalman,
# a --set override), eval, simulate, detect, eval-detector, bench backend with tuning, train motion and
# train detector (a few deterministic single-thread steps).
set -euo pipefail
OUT=${1:?usage: refactor_golden.sh OUT [UAVSWARM_GT_ROOT]}
GT=${2:-../shared/data/uavswarm/train}
HERE=$(cd "$(dirname "$0")" && pwd)
S="python -m sctmot"
export OMP_NUM_THREADS=1
mkdir -p "$OUT"
log() { echo "== $*" >&2; }

log forecast
$S forecast --gt "$GT" --split uavswarm-val --predictors cv,cv-last,kalman,eqmotion,smtp --json "$OUT/forecast.json" \
  > "$OUT/forecast.stdout"
$S forecast --gt "$GT" --split uavswarm-val --history 12 --predictors cv,cv@8,kalman --weights t12=smtp-T12 \
  --json "$OUT/forecast-T12.json" > "$OUT/forecast-T12.stdout"

log perturb
for p in medium hard "$HERE/perturb-clutter.yaml"; do
  n=$(basename "$p" .yaml)
  $S perturb --gt "$GT" --split uavswarm-val --preset "$p" --seed 3 --out "$OUT/det-$n" > "$OUT/perturb-$n.stdout"
done

log track + eval
$S track --seqs "$GT" --split uavswarm-val --detections "$OUT/det-medium" --out "$OUT/res-smtp"
$S track --seqs "$GT" --split uavswarm-val --detections "$OUT/det-hard" --out "$OUT/res-kalman" --predictor kalman \
  --set spatial.sigma=0.8
for r in smtp kalman; do
  $S eval --gt "$GT" --split uavswarm-val --results "$OUT/res-$r" --json "$OUT/eval-$r.json" > "$OUT/eval-$r.stdout"
done

log bench backend
$S bench backend --gt "$GT" --split uavswarm-val --detections "$OUT/det-perturb-clutter" \
  --trackers sctmot,sctmot+kalman,bytetrack,rf-bytetrack --tune-on "$GT" --tune-presets easy --tune-seqs 2 \
  --json "$OUT/backend.json" > "$OUT/backend.stdout"

log simulate + detect + eval-detector
$S simulate --preset synthswarm --sequences 1 --frames 40 --seed 5 --out "$OUT/sim" > /dev/null
$S detect --seqs "$OUT/sim/test" --out "$OUT/det-sim" --threads 1 > "$OUT/detect.stdout"
$S eval-detector --data "$OUT/sim/test" --weights detector-nano-synthswarm --threads 1 --json "$OUT/evaldet.json" \
  > "$OUT/evaldet.stdout"

log train motion + detector
$S simulate --preset mini --seed 1 --out "$OUT/mini" > /dev/null
$S train motion --data "$OUT/mini" --epochs 2 --history 4 --horizon 3 --model f=16 --model heads=2 \
  --model embed_dim=8 --model d_out=16 --model decoder_hidden=16 --out "$OUT/mini-smtp.safetensors" > /dev/null
$S train detector --data "$OUT/mini" --preset nano --iters 2 --batch-size 2 --threads 1 --seed 0 --device cpu \
  --out "$OUT/mini-det.safetensors" > /dev/null 2>&1
log done
