include: test.yaml
name: test_250
description: >-
  The frozen test benchmark: test.yaml (same seed, so its first 24 scenes are test.yaml's) with
  250 scenes, the size of the frozen novel benchmark (scenarios/novel_250.yaml, sized from the
  paired AP differences of results/novel), giving every method 1 000 SMA trials per task (4 per
  scene). Frozen with
  `python -m harness freeze scenarios/test_250.yaml --out benchmarks/test --workers 2`.
scenes: 250
