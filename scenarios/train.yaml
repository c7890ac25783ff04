include: base.yaml
name: train
description: >-
  Training scenes of the paper (Sec. 5.1): one occluder of a train shape of the 8 train categories
  in front of a train-split cabinet or table, one robot position per scene. Data collection only;
  never used to report test numbers.
seed: 1000
scenes: 2000
occluders:
  count: 1
  split: train
  yaw_deg: [-180, 180]
