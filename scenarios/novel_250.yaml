include: novel.yaml
name: novel_250
description: >-
  The frozen novel benchmark: novel.yaml (same seed, so its first 24 scenes are novel.yaml's)
  with 250 scenes, sized from the paired AP differences of results/novel (24 scenes: 95%
  half-widths 5-12 points, median about 9) to bring the median pair to about +-3 points, and
  to give every method 1 000 SMA trials per task (4 per scene). Frozen with
  `python -m harness freeze scenarios/novel_250.yaml --out benchmarks/novel --workers 2`.
scenes: 250
