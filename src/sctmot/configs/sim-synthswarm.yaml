# SynthSwarm `synthswarm`: the benchmark. 640x384, 150-300 frames, 2-40 UAVs,
# fixed-seed splits OUT/{train,val,test}/SEQ with 24/6/10 sequences.
name: synthswarm
splits: {train: 24, val: 6, test: 10}
scene:
  size: [640, 384]
  frames: [150, 300]
  sprite_px: [9.0, 45.0]
  sprite_clip: [4.0, 60.0]
  dynamics:
    n_uav: [2, 40]
