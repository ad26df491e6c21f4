# Weight-free SCT-MOT: the batched Kalman filter instead of SMTP for tracklets with T frames of history.
predictor: kalman
