# Shared defaults of the benchmark (the paper's protocol, docs/PROTOCOL.md); the other scenarios include this.
name: base
version: 2
description: >-
  The paper's world and camera at real-world scale: cabinets and tables, occluders in a band
  between the robot and the target, a Panda standing 2.3-2.6 x the target's front distance plus
  0.2-0.4 m away, a 448x448 depth camera 5 m away. The occluder size, band and stand-off depart
  from the released constants so that the occluders decide outcomes (docs/PROTOCOL.md, section 5).
task: both
seed: 0
scenes: 10
target:
  categories: [cabinet, table]
  split: train
occluders:
  count: 1
  split: train
  # Released code: band [1.01, 1.1], scale 0.35 (chairs 0.50-0.58), no stand-off. Measured effect
  # of each change: docs/PROTOCOL.md section 5.
  band: [1.2, 1.8]
  lateral: 1.05
  yaw_deg: [0, 0]
  scale: [0.5, 0.7]
  scale_by_category: {chair: [0.9, 1.1], folding_chair: [0.9, 1.1]}
robot:
  x_range: [2.3, 2.6]
  y_range: [-0.75, 0.75]
  standoff: [0.2, 0.4]
  per_scene: 1
camera:
  width: 448
  height: 448
  fov_deg: 35
  near: 0.1
  far: 100
  distance: 5.0
  elevation_deg: 18
  points: 10000
