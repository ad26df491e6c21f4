# YOLOX-nano widths (depthwise), 640x384 training input: the shipped CPU preset (the bundled weights run at 704x416).
# The short CPU schedule uses AdamW (SGD at the paper's lr 0.002 barely moves in a few thousand steps from scratch).
model:
  depth: 0.33
  width: 0.25
  depthwise: true
  input_size: [640, 384]
train:
  iters: 3000
  batch_size: 8
  optimizer: adamw
  lr: 0.002
  weight_decay: 0.0005
  warmup: 150
  ema_tau: 300
  augment:
    crop: [256, 256]
