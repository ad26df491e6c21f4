# SynthSwarm clips whose UAVs all look the same (one sprite model per swarm: airframe, colours, span): the #19
# check that appearance makes nothing worse where it carries no identity. Everything else is the synthswarm preset's.
# sctmot simulate --out data/identical --preset benchmarks/sim-identical.yaml --seed 11
name: identical
splits: {}
sequences: 6
scene:
  size: [640, 384]
  frames: [150, 150]
  sprite_px: [9.0, 45.0]
  sprite_clip: [4.0, 60.0]
  identical_look: true
  dynamics:
    n_uav: [10, 30]
