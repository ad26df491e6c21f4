# The recipe of the bundled weights/eqmotion.safetensors (sctmot.train.motion.TrainMotionConfig): SMTP's recipe
# with EqMotion anchored on the Kalman forecast, 6 epochs.
#   sctmot train motion --config train-motion-eqmotion --data ../shared/data/uavswarm/train,data/synthswarm/train \
#     --split uavswarm-train --out runs/motion/eqmotion.safetensors
predictor: eqmotion
history: 8
horizon: 12
epochs: 6
batch_size: 32
lr: 0.0005
patience: 4
max_minutes: 40.0
val_fraction: 0.15
duplicate: 0.5
balance: 1.0
select: sequence
keep_epochs: true
seed: 0
model:
  anchor: kalman
