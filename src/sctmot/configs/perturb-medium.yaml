# Perturbed-gt detections, preset `medium`: the sctmot.detections.PerturbConfig defaults, written out (DESIGN §4).
center_jitter: 0.06      # centre jitter std, fraction of the box size
size_jitter: 0.06        # log-normal size jitter std
miss_rate: 0.05          # random misses
burst_start: 0.005       # per observed frame, chance that a burst of misses starts
burst_len: [3, 10]       # burst length, frames (uniform)
tiny_px: 16.0            # boxes with sqrt(w h) below this ...
tiny_miss_rate: 0.08     # ... are missed this much more often
low_score_share: 0.15    # true detections scored in low_score_range (below the tracker's high threshold)
low_score_range: [0.1, 0.45]
high_score_range: [0.6, 1.0]
fp_near_rate: 0.02       # per gt box, chance of a false positive near it ...
fp_near_dist: [1.5, 4.0] # ... at this many box sizes from its centre
fp_far_per_frame: 0.2    # Poisson mean of false positives away from targets, per frame
fp_score_range: [0.1, 0.7]
