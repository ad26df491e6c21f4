# SynthSwarm `mini`: three short 320x192 sequences (OUT/SEQ) for tests and smoke runs.
name: mini
splits: {}
sequences: 3
scene:
  size: [320, 192]
  frames: [40, 40]
  sprite_px: [8.0, 24.0]
  sprite_clip: [4.0, 40.0]
  birds: [0, 2]
  specks: [0, 4]
  dynamics:
    n_uav: [3, 8]
