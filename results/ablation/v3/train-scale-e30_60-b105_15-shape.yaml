include: ../../../scenarios/train.yaml
name: v3_train_scale_e30_60_b105_15_shape
occluders:
  size: scale
  band:
  - 1.05
  - 1.5
  pick: shape
  exact_count: true
camera:
  elevation_deg:
  - 30
  - 60
