include: novel.yaml
name: demo
description: >-
  What `make demo` runs: the first 10 scenes of novel.yaml (same seed, so the same scenes,
  points and rollouts as results/novel scenes 0-9), sized to finish in about 15 minutes on 2
  CPU cores. The committed reference of the same world is results/novel (24 scenes).
scenes: 10
