include: test.yaml
name: test_720
description: >-
  The frozen test benchmark: test.yaml (same seed, so its first 24 scenes are test.yaml's) with
  720 scenes, the size of the frozen novel benchmark (scenarios/novel_720.yaml, sized from the
  paired AP differences of results/reference/novel at 250 scenes to bring every pair within +-3
  points), giving every method 2 880 SMA trials per task (4 per scene). Frozen with
  `python -m harness freeze scenarios/test_720.yaml --out benchmarks/test --workers 2`.
scenes: 720
