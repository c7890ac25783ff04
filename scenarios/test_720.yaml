include: test_560.yaml
name: test_720
description: >-
  The frozen test benchmark at its final size: test_560.yaml (same seed and scenes, so its first
  560 scenes are the set frozen at 560, and its first 360 the set frozen at 360) grown to 720
  scenes. At 560 scenes the 30 paired AP differences of results/reference/test had 95%
  half-widths up to 3.04 points (pull, O2O-M minus Ours; push's widest 2.87, O2O-M minus W2A):
  the 360-to-560 growth, sized by the square-root law with a 5% margin (predicted widest +-2.85),
  left one pair over +-3, because that pair's width shrank more slowly than the law (3.41 at 360,
  3.04 at 560). 720 scenes give the law a 12% margin (predicted widest +-2.68) and, at that
  pair's own measured rate (width ~ n^-0.26), +-2.84. Every method gets 2 880 SMA trials per
  task (4 per scene), as on the novel set. Grown with
  `python -m harness freeze scenarios/test_720.yaml --out benchmarks/test --workers 2`.
scenes: 720
