include: base.yaml
name: novel
description: >-
  Generalisation to unseen occluder categories: 1-5 occluders of the 4 novel categories
  (dispenser, jar, kettle, folding chair) in front of test-split cabinets and tables. The
  reference run (results/novel); scenarios/demo.yaml is its first 10 scenes.
seed: 4000
scenes: 24
evaluation:
  points_per_scene: 30
  sma_proposals_per_scene: 4
target:
  split: test
occluders:
  count: [1, 5]
  # Room for five occluders (base.yaml's band fits two or three): docs/PROTOCOL.md section 5.
  band: [1.05, 2.0]
  lateral: 1.5
  split: novel
  yaw_deg: [-180, 180]
