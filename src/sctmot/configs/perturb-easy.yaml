# Perturbed-gt detections, preset `easy` (sctmot.detections.PerturbConfig; fields not named keep medium's defaults).
center_jitter: 0.03
size_jitter: 0.03
miss_rate: 0.02
burst_start: 0.002
burst_len: [2, 5]
tiny_miss_rate: 0.03
low_score_share: 0.05
fp_near_rate: 0.005
fp_far_per_frame: 0.05
