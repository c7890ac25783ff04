include: ../../../scenarios/train.yaml
name: v3_train_tall_e15_30_b105_15_shape
occluders:
  size: reach
  reach:
  - 0.9
  - 1.3
  scale_by_category:
    basket:
    - 0.5
    - 0.9
    box:
    - 0.4
    - 1.1
    bucket:
    - 0.45
    - 0.75
    chair:
    - 0.95
    - 1.35
    trash_can:
    - 0.5
    - 1.1
    dispenser:
    - 0.7
    - 1.4
    folding_chair:
    - 0.95
    - 1.3
    bottle:
    - 0.3
    - 0.5
    bowl:
    - 0.3
    - 0.45
    pot:
    - 0.3
    - 0.5
    jar:
    - 0.25
    - 0.45
    kettle:
    - 0.25
    - 0.4
  band:
  - 1.05
  - 1.5
  pick: shape
  exact_count: true
camera:
  elevation_deg:
  - 15
  - 30
