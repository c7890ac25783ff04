include: base.yaml
name: test
description: >-
  Generalisation to clutter: 1-5 occluders of held-out test shapes of the 8 train categories, in
  front of test-split cabinets and tables. Measures F-score / AP on labelled points and SMA.
seed: 3000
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
  split: test
  yaw_deg: [-180, 180]
