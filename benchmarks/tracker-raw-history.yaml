# The tracker defaults with smooth_history off: the motion predictor sees the raw detection centres (the default
# until 2026-12-20). The ablation in BENCHMARKS.md "Tracking back-end".
smooth_history: false
