include: train.yaml
name: train_multi
description: >-
  O2O-M's training scenes: like train.yaml but with 1-5 occluders of the train shapes, so the
  multi-occluder baseline sees as many interactions as the others, in cluttered scenes.
seed: 2000
occluders:
  count: [1, 5]
  # Room for five occluders (base.yaml's band fits two or three): docs/PROTOCOL.md section 5.
  band: [1.05, 2.0]
  lateral: 1.5
