# SynthSwarm clips whose camera moves (track and pan, as the synthswarm preset draws them): the CMC check of #18 on
# more moving-camera sequences than the test split's five. Everything else is the synthswarm preset's.
# sctmot simulate --out data/cmc-moving --preset benchmarks/sim-cmc-moving.yaml --seed 7
name: cmcmoving
splits: {}
sequences: 12
scene:
  size: [640, 384]
  frames: [150, 150]
  sprite_px: [9.0, 45.0]
  sprite_clip: [4.0, 60.0]
  dynamics:
    n_uav: [10, 40]
  camera:
    modes: [track, pan]
