# benchmarks/test grown from test-250.yaml to 720 scenes without relabelling (docs/REFERENCE.md, step 4):
# frozen with --free-space-scenes 250, so the 470 new scenes get no free-space labels and the set's
# occluder influence stays that of its first 250. 720: the 1/sqrt(n) estimate from the 250-scene test run's
# widest paired AP half-widths (push ±5.00: about 694 scenes; pull ±4.83: about 648) for ±3 points.
include: test-250.yaml
name: test-720
scenes: 720
