# YOLOX-s widths at 1088x1088: the paper's setting (Sec. IV-B), for GPU users. SGD lr 0.002, momentum 0.9, wd 5e-4.
model:
  depth: 0.33
  width: 0.50
  depthwise: false
  input_size: [1088, 1088]
train:
  iters: 60000
  batch_size: 8
  optimizer: sgd
  lr: 0.002
  momentum: 0.9
  weight_decay: 0.0005
  warmup: 1000
  ema_tau: 2000
  augment:
    crop: [640, 640]
