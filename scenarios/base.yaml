# Shared defaults of the paper's protocol (../shared/SPEC.md); the other scenarios include this.
name: base
version: 1
description: >-
  The paper's world and camera: cabinets and tables, occluders in a band in front of the target,
  a Panda standing 2.3-2.6 x the target's front distance away, a 448x448 depth camera 5 m away.
task: both
seed: 0
scenes: 10
target:
  categories: [cabinet, table]
  split: train
occluders:
  count: 1
  split: train
  band: [1.01, 1.1]
  lateral: 1.05
  yaw_deg: [0, 0]
  scale: [0.35, 0.35]
robot:
  x_range: [2.3, 2.6]
  y_range: [-0.75, 0.75]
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
