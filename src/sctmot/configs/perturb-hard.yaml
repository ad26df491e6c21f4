# Perturbed-gt detections, preset `hard` (sctmot.detections.PerturbConfig; fields not named keep medium's defaults).
center_jitter: 0.10
size_jitter: 0.10
miss_rate: 0.10
burst_start: 0.01
burst_len: [5, 20]
tiny_miss_rate: 0.15
low_score_share: 0.25
fp_near_rate: 0.05
fp_far_per_frame: 0.5
