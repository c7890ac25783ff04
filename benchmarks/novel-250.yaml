# The scenario benchmarks/novel is frozen from: scenarios/novel.yaml at 250 scenes (docs/REFERENCE.md, step 4).
# A larger file of the same kind (more scenes, another name) grows the set without relabelling.
include: ../scenarios/novel.yaml
name: novel-250
scenes: 250
