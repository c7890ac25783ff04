include: ../../scenarios/train.yaml
name: abl_a3
