# SynthSwarm clips from a fast-panning, shaking camera (pan 0.1-0.25 rad/s, about 2-6 px/frame at 640 px and 30 fps;
# shake up to 0.006 rad): the regime the #18 report names, where camera motion dominates each UAV's own.
name: cmcfast
splits: {}
sequences: 8
scene:
  size: [640, 384]
  frames: [150, 150]
  sprite_px: [9.0, 45.0]
  sprite_clip: [4.0, 60.0]
  dynamics:
    n_uav: [10, 40]
  camera:
    modes: [pan]
    pan_rate: [0.1, 0.25]
    shake: [0.002, 0.006]
