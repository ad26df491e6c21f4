# A perturbation unlike the easy/medium/hard presets the tracker was tuned on (overrides of `medium`):
# heavy box jitter (1.5x hard) but few misses and little clutter. For the robustness check in BENCHMARKS.md.
center_jitter: 0.15
size_jitter: 0.15
miss_rate: 0.03
burst_start: 0.002
burst_len: [2, 6]
low_score_share: 0.10
fp_near_rate: 0.01
fp_far_per_frame: 0.1
