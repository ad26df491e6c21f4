# YOLOX-tiny widths, 640x384 input (about 7 frames/s on the 2-core CPU: see BENCHMARKS).
model:
  depth: 0.33
  width: 0.375
  depthwise: false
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
