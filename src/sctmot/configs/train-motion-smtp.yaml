# The recipe of the bundled weights/smtp.safetensors (sctmot.train.motion.TrainMotionConfig; fields not named
# keep their defaults). Data: uavswarm-train (28 of the 36 UAVSwarm training recordings) and a SynthSwarm draw:
#   sctmot train motion --config train-motion-smtp --data ../shared/data/uavswarm/train,data/synthswarm/train \
#     --split uavswarm-train --out runs/motion/smtp.safetensors
# (data/synthswarm from `sctmot simulate --preset synthswarm --seed 0 --out data/synthswarm`.) T = 16 and T = 12
# variants (smtp-T16, smtp-T12): the same with --history 16 / 12.
predictor: smtp
history: 8
horizon: 12
epochs: 10
batch_size: 32
lr: 0.0005
patience: 4
max_minutes: 45.0
val_fraction: 0.15
duplicate: 0.5
balance: 1.0             # every recording weighted relative to its cv difficulty
select: sequence         # epoch written: lowest mean per-sequence ADE ratio to cv
keep_epochs: true
seed: 0
model:
  decode: flatten
