include: ../../scenarios/train_multi.yaml
name: abl_m3
