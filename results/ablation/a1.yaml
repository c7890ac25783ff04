include: ../../scenarios/train.yaml
name: abl_a1
occluders:
  band: [1.01, 1.1]
robot:
  standoff: [0, 0]
