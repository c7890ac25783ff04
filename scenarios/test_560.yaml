include: test_360.yaml
name: test_560
description: >-
  The frozen test benchmark at its final size: test_360.yaml (same seed and scenes, so its first
  360 scenes are the set frozen at 360) grown to 560 scenes. At 360 scenes the 30 paired AP
  differences of results/reference/test had 95% half-widths up to 3.55 points (push, Random minus
  Ours; pull's widest 3.41, O2O-M minus Ours); the width shrinks with the square root of the
  number of scenes, so (3.55 / 3)^2 x 360 = 504 scenes would bring the widest exactly to +-3. The
  novel set, sized the same way with a 4% margin on the width, landed at 2.9986 against a
  predicted 2.9, so 560 leave about 5% (predicted widest +-2.85). Every method gets 2 240 SMA
  trials per task (4 per scene). Grown with
  `python -m harness freeze scenarios/test_560.yaml --out benchmarks/test --workers 2`.
scenes: 560
