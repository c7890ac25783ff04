include: ../../scenarios/train.yaml
name: abl_a2
robot:
  standoff: [0, 0]
