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
collection:
  # Pull successes are rare among 1-5 occluders: at the pilot's yield the 300 pull successes need
  # about 2 300 scenes (data/reference/README.md). Scene i is the same whatever the count, and
  # collection stops once the quotas are met, so the push data never reaches the extra scenes.
  scenes: 3000
