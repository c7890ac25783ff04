include: ../../scenarios/train_multi.yaml
name: abl_m0
occluders:
  band: [1.01, 1.1]
  scale: [0.35, 0.35]
  scale_by_category: {chair: [0.5, 0.58], folding_chair: [0.5, 0.58]}
robot:
  standoff: [0, 0]
