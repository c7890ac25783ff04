include: train.yaml
name: train_multi
description: >-
  O2O-M's training scenes: like train.yaml but with 1-5 occluders of the train shapes, so the
  multi-occluder baseline sees as many interactions as the others, in cluttered scenes.
seed: 2000
occluders:
  count: [1, 5]
