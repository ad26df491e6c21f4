# sctmot train appearance --config train-appearance (sctmot.train.appearance.TrainAppearanceConfig):
# the recipe of the bundled appearance-synthswarm weights. `model:` overrides AppearanceConfig fields.
model: {}
clip: 16              # T' frames per training clip
max_ids: 16           # identities per clip
clips_per_step: 4
steps_per_epoch: 250
epochs: 5
lr: 0.002
weight_decay: 0.0005
warmup_steps: 50
jitter: 0.08          # detector-like box noise before cropping (fraction of the box size)
min_visibility: 0.3
photometric: 0.15
val_clips: 80
max_minutes: 0.0
threads: 0
seed: 0
