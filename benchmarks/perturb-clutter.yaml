# A perturbation unlike the easy/medium/hard presets the tracker was tuned on (overrides of `medium`):
# light jitter, but long miss bursts, many low scores and false positives close to the UAVs. For the
# robustness check in BENCHMARKS.md.
center_jitter: 0.04
size_jitter: 0.04
miss_rate: 0.12
burst_start: 0.02
burst_len: [10, 30]
low_score_share: 0.40
fp_near_rate: 0.10
fp_near_dist: [1.2, 3.0]
fp_far_per_frame: 1.0
