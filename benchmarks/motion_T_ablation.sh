#!/usr/bin/env bash
# Window-size ablation (paper Table 3 axis): SMTP trained at T in {4, 8, 12, 16} with short runs, then
# forecast on the held-out uavswarm-val sequences. All four are scored on the same windows (those
# with 16 + 12 consecutive observed frames; a model with T < 16 gets the last T history frames).
#
# Usage:
#   benchmarks/motion_T_ablation.sh train T [T ...]   # trains the given T values in parallel (1 thread each)
#   benchmarks/motion_T_ablation.sh eval               # forecast table + JSON of the four models
# Environment: DATA (training roots, default ../shared/data/uavswarm/train,data/synthswarm/train),
#              GT (scored root, default ../shared/data/uavswarm/train), OUT (runs/motion/ablation),
#              EPOCHS (4), MINUTES (25: wall-clock cap per run),
#              RECIPE (recipe YAML, default train-motion-smtp: the shipped smtp.safetensors recipe; the T-ablation
#              figures in docs/log were trained with its flags before it was a file, without --keep-epochs).
set -euo pipefail
DATA=${DATA:-../shared/data/uavswarm/train,data/synthswarm/train}
GT=${GT:-../shared/data/uavswarm/train}
OUT=${OUT:-runs/motion/ablation}
EPOCHS=${EPOCHS:-4}
MINUTES=${MINUTES:-25}
RECIPE=${RECIPE:-train-motion-smtp}  # a recipe YAML or bundled name; EPOCHS / MINUTES override its length
mkdir -p "$OUT"
case "${1:-}" in
  train)
    shift
    for T in "$@"; do
      OMP_NUM_THREADS=1 sctmot train motion --config "$RECIPE" --data "$DATA" --split uavswarm-train --history "$T" \
        --epochs "$EPOCHS" --max-minutes "$MINUTES" --threads 1 --out "$OUT/smtp_T$T.safetensors" \
        > "$OUT/train_T$T.log" 2>&1 &
    done
    wait
    ;;
  eval)
    OMP_NUM_THREADS=1 sctmot forecast --gt "$GT" --split uavswarm-val --history 16 --horizon 12 --predictors cv,kalman \
      --weights "smtp-T4=$OUT/smtp_T4.safetensors" --weights "smtp-T8=$OUT/smtp_T8.safetensors" \
      --weights "smtp-T12=$OUT/smtp_T12.safetensors" --weights "smtp-T16=$OUT/smtp_T16.safetensors" \
      --json "$OUT/forecast_T16windows.json" 2>/dev/null | tee "$OUT/forecast_T16windows.txt"
    ;;
  *)
    echo "usage: $0 train T [T ...] | eval" >&2
    exit 2
    ;;
esac
