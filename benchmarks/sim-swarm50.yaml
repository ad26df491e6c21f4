# Two 640x384 SynthSwarm clips with 50 UAVs each: the 50-UAV timing case of `sctmot bench backend`
# (benchmarks/backend_swarm50.sh). Everything else is the synthswarm preset's.
name: swarm50
splits: {}
sequences: 2
scene:
  size: [640, 384]
  frames: [200, 200]
  sprite_px: [9.0, 30.0]
  sprite_clip: [4.0, 60.0]
  dynamics:
    n_uav: [50, 50]
