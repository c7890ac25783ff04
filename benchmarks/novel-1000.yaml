# benchmarks/novel grown from novel-250.yaml to 1000 scenes without relabelling (docs/REFERENCE.md, step 4):
# frozen with --free-space-scenes 250, so the 750 new scenes get no free-space labels and the set's
# occluder influence stays that of its first 250. 1000: the 1/sqrt(n) estimate from the 250-scene novel
# run's widest paired AP half-widths (push ±5.78: about 927 scenes; pull ±5.86: about 955) for ±3 points.
include: novel-250.yaml
name: novel-1000
scenes: 1000
