# The scenario benchmarks/test is frozen from: scenarios/test.yaml at 250 scenes (docs/REFERENCE.md, step 4).
# A larger file of the same kind (more scenes, another name) grows the set without relabelling.
include: ../scenarios/test.yaml
name: test-250
scenes: 250
