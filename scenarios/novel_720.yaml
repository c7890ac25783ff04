include: novel_250.yaml
name: novel_720
description: >-
  The frozen novel benchmark at its final size: novel_250.yaml (same seed and scenes, so its
  first 250 scenes are the set frozen at 250) grown to 720 scenes. At 250 scenes the 30 paired
  AP differences of results/reference/novel had 95% half-widths of 1.8-4.9 points; the width
  shrinks with the square root of the number of scenes, so (4.9 / 3)^2 x 250 = 667 scenes would
  bring the widest exactly to +-3; 720 leave about 4% for the sampling error of the half-widths
  themselves (predicted widest +-2.9). Every method gets 2 880 SMA trials per task (4 per scene).
  Grown with `python -m harness freeze scenarios/novel_720.yaml --out benchmarks/novel --workers 2`.
scenes: 720
