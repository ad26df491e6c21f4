# Report exactly the associated detection boxes, only in frames where a tracklet is detected
# (no smoothing towards the prediction, no coasting through missed frames).
smoothing: 0.0
report_lost: 0
