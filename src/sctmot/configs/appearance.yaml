# The appearance branch (sctmot.models.appearance.AppearanceConfig): the defaults, written out.
crop: 32                  # px side of each detection's crop
context: 1.3              # the crop covers the box scaled by this
min_box: 6.0              # px: smaller boxes are widened to this before cropping
stem_stride: 2
widths: [16, 32, 64]      # ResNet18 stages kept (2 BasicBlocks each)
parts: 4                  # n part-attention maps
dim: 32                   # d per part
window: 16                # T' frames pooled by the posture attention
posture_temperature: 0.1
temperature: 0.1          # P_A softmax temperature in L_asso
