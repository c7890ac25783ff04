include: test.yaml
name: test_360
description: >-
  The frozen test benchmark, first stage: test.yaml (same seed, so its first 24 scenes are
  test.yaml's) with 360 scenes. The novel set needed 720 scenes for every paired AP difference
  to be within +-3 points (scenarios/novel_720.yaml); the test set's variances may differ, so it
  is frozen and run at 360 first, and grown (a scenario with `include: test_360.yaml` and more
  scenes, frozen into the same directory) to the size its own half-widths call for. Frozen with
  `python -m harness freeze scenarios/test_360.yaml --out benchmarks/test --workers 2`.
scenes: 360
