# SynthSwarm `paper`: AIRMOT-like 1920x1080 video, OUT/{train,test}/SEQ with 12/8 sequences.
name: paper
splits: {train: 12, test: 8}
scene:
  size: [1920, 1080]
  frames: [300, 600]
  sprite_px: [8.0, 40.0]
  sprite_clip: [4.0, 60.0]
  birds: [0, 6]
  specks: [0, 12]
  dynamics:
    n_uav: [2, 40]
