include: base.yaml
name: smoke
description: >-
  A tiny end-to-end check for tests and CI: two scenes with 1-2 novel occluders, a small camera
  and few points. Numbers from it mean nothing; it proves every stage runs.
seed: 7
scenes: 2
target:
  split: test
occluders:
  count: [1, 2]
  split: novel
camera:
  width: 256
  height: 256
  points: 2000
evaluation:
  points_per_scene: 4
  sma_proposals_per_scene: 2
  bootstrap: 100
collection:
  scenes: 40
  anchors_per_scene: 4
