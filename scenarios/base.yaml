# Shared defaults of the benchmark (the paper's protocol, docs/PROTOCOL.md); the other scenarios include this.
name: base
version: 3
description: >-
  The paper's world and camera at real-world scale: cabinets and tables, occluders in a band
  between the robot and the target, a Panda standing 2.3-2.6 x the target's front distance plus
  0.2-0.4 m away, a 448x448 depth camera 5 m away. World 3 sizes each occluder by reach: its top is
  drawn at 0.9-1.3 x the top of the target's movable parts, within its category's real heights
  (tabletop objects stand on a box), because world 2's occluders were lower than the parts the arm
  reaches and removing them changed 8% of push labels. The band and the size rule were chosen by a
  sweep on the development scenarios (docs/PROTOCOL.md, section 5; results/ablation/v3).
task: both
seed: 0
scenes: 10
target:
  categories: [cabinet, table]
  split: train
occluders:
  count: 1
  split: train
  # Released code: band [1.01, 1.1], scale 0.35 (chairs 0.50-0.58), no stand-off, no reach sizing.
  # Measured effect of each change: docs/PROTOCOL.md section 5.
  band: [1.05, 1.5]
  lateral: 1.05
  yaw_deg: [0, 0]
  size: reach
  reach: [0.9, 1.3]
  # Bounding-box diagonals (m) that keep each category's width plausible at its drawn height.
  scale_by_category:
    basket: [0.5, 0.9]
    box: [0.4, 1.1]
    bucket: [0.45, 0.75]
    chair: [0.95, 1.35]
    trash_can: [0.5, 1.1]
    dispenser: [0.7, 1.4]
    folding_chair: [0.95, 1.3]
    bottle: [0.3, 0.5]
    bowl: [0.3, 0.45]
    pot: [0.3, 0.5]
    jar: [0.25, 0.45]
    kettle: [0.25, 0.4]
  exact_count: true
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
  # A scenario may draw both per scene ([min, max]); higher cameras lowered influence in the sweep.
  elevation_deg: 18
  azimuth_deg: 0
  points: 10000
