#!/usr/bin/env bash
# Cross-validation of the shipped training recipes over UAVSwarm recordings nobody tuned on.
#
# Every choice behind smtp.safetensors was made while looking at uavswarm-val, so its figures there are somewhat
# optimistic. Here the 28 uavswarm-train recordings are dealt into FOLDS folds (sorted names, round robin); for each
# fold SMTP (the smtp.safetensors recipe) and EqMotion (the eqmotion.safetensors recipe) are trained on the other
# folds plus SynthSwarm train and forecast the fold's recordings against cv and the Kalman filter. uavswarm-val
# is not used at all.
#
# Usage:
#   benchmarks/motion_cv.sh folds              # symlink the fold roots under OUT (also done by train)
#   benchmarks/motion_cv.sh train K [K ...]    # trains SMTP and EqMotion for the given folds, JOBS at a time
#   benchmarks/motion_cv.sh eval               # forecast each fold's held-out recordings; JSON per fold + summary
# Environment: GT (UAVSwarm root, default ../shared/data/uavswarm/train), SYNTH (extra training root, default
#              data/synthswarm/train), OUT (runs/motion/cv), FOLDS (4), JOBS (2: parallel trainings, one thread each),
#              PREDICTORS (smtp eqmotion).
set -euo pipefail
GT=${GT:-../shared/data/uavswarm/train}
SYNTH=${SYNTH:-data/synthswarm/train}
OUT=${OUT:-runs/motion/cv}
FOLDS=${FOLDS:-4}
JOBS=${JOBS:-2}
PREDICTORS=${PREDICTORS:-smtp eqmotion}
# each predictor's recipe is src/sctmot/configs/train-motion-<predictor>.yaml (the shipped weights' own)

make_folds() {
  python - "$GT" "$OUT" "$FOLDS" <<'EOF'
import sys
from pathlib import Path

from sctmot.io import discover_sequences
from sctmot.io.splits import select_split

gt, out, folds = sys.argv[1], Path(sys.argv[2]), int(sys.argv[3])
seqs = sorted(select_split(discover_sequences(gt), "uavswarm-train"), key=lambda s: s.name)
for k in range(folds):
    for part in ("train", "heldout"):
        d = out / f"fold{k}" / part
        d.mkdir(parents=True, exist_ok=True)
        for link in d.iterdir():
            link.unlink()
    for i, s in enumerate(seqs):
        part = "heldout" if i % folds == k else "train"
        (out / f"fold{k}" / part / s.name).symlink_to(Path(s.path).resolve(), target_is_directory=True)
    print(f"fold{k}: held out " + " ".join(s.name for i, s in enumerate(seqs) if i % folds == k))
EOF
}

case "${1:-}" in
  folds)
    make_folds
    ;;
  train)
    shift
    make_folds
    for K in "$@"; do
      for P in $PREDICTORS; do
        while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do sleep 5; done
        OMP_NUM_THREADS=1 sctmot train motion --config "train-motion-$P" --data "$OUT/fold$K/train,$SYNTH" \
          --split all --threads 1 --out "$OUT/fold$K/$P.safetensors" > "$OUT/fold$K/train_$P.log" 2>&1 &
      done
    done
    wait
    ;;
  eval)
    for d in "$OUT"/fold*/; do
      K=$(basename "$d")
      W=()
      for P in $PREDICTORS; do W+=(--weights "$P=$d$P.safetensors"); done
      OMP_NUM_THREADS=1 sctmot forecast --gt "$d/heldout" --predictors cv,kalman "${W[@]}" --per-sequence \
        --json "$d/forecast.json" 2>/dev/null > "$d/forecast.txt"
      echo "== $K"; sed -n 1,$((4 + $(wc -w <<< "$PREDICTORS")))p "$d/forecast.txt"
    done
    python - "$OUT" <<'EOF'
import json
import sys
from pathlib import Path

out = Path(sys.argv[1])
runs = [json.loads(p.read_text()) for p in sorted(out.glob("fold*/forecast.json"))]
names = list(runs[0]["predictors"])
print(f"\n{len(runs)} folds, pooled over every held-out window (ADE px / FDE px / own / shared; ADE vs cv)")
tot = {n: {"w": 0, "ade": 0.0, "fde": 0.0, "own": 0.0, "shared": 0.0} for n in names}
for r in runs:
    for n in names:
        s = r["predictors"][n]
        t = tot[n]
        t["w"] += s["windows"]
        for key, field in (("ade", "ADE_px"), ("fde", "FDE_px"), ("own", "ADE_own_px"), ("shared", "ADE_shared_px")):
            t[key] += s[field] * s["windows"]  # own/shared are over the >= 2-UAV windows, nearly all of them
cv = tot["cv"]["ade"] / tot["cv"]["w"]
for n, t in tot.items():
    a = {k: t[k] / t["w"] for k in ("ade", "fde", "own", "shared")}
    print(f"{n:10s} {a['ade']:.3f} / {a['fde']:.3f} / {a['own']:.3f} / {a['shared']:.3f}  {100 * (1 - a['ade'] / cv):+.1f} %")
seqs = [(s, r["per_sequence"][s]) for r in runs for s in r["per_sequence"] if r["per_sequence"][s]["cv"]["windows"]]
best = {n: sum(min(names, key=lambda m: d[m]["ADE_px"]) == n for _, d in seqs) for n in names}
print(f"lowest ADE on how many of the {len(seqs)} held-out recordings: " + ", ".join(f"{n} {b}" for n, b in best.items()))
ratio = {n: [d[n]["ADE_px"] / d["cv"]["ADE_px"] for _, d in seqs] for n in names}
print("ADE / cv's ADE over the recordings, mean / median / worst: "
      + ", ".join(f"{n} {sum(r) / len(r):.3f} / {sorted(r)[len(r) // 2]:.3f} / {max(r):.3f}" for n, r in ratio.items()))
EOF
    ;;
  *)
    echo "usage: $0 folds | train K [K ...] | eval" >&2
    exit 2
    ;;
esac
