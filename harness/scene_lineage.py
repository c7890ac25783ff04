"""Scene-code digests declared equivalent: code changes that alter no scene's result.

A run's per-scene results are keyed by :func:`harness.provenance.scene_code_digest`, a digest of
every module a scene's work may run, so any edit of that code makes a resumed run simulate every
scene again (a reference run: many hours). Some edits cannot change a result: how a cache file is
written, what a training checkpoint keeps beside its weights. Each such edit is declared here,
from the digest after it to the digest before it, with what changed and the recheck that showed
the new code gives the same results (``harness recheck RUN --sample N``: every rechecked scene
identical, re-simulated from nothing by the new code). A run then reuses results whose digest
leads back to the current one (:func:`accepted`). Declare nothing that could move a label, a
score or a rollout: that is another result, and its run must be simulated again.

This module is left out of both digests (it names them, so it cannot be part of what it names).
"""

from __future__ import annotations

EQUIVALENT: dict[str, dict[str, str]] = {
    "800f9e36bf0115ca": {
        "same_as": "c54c2e72c72cb80e",
        "change": "MJCF targets (harness.assets.mjcf) read through the target loader and scaled folders; "
        "the scenario's target.folders take MJCF files; metrics.f_score takes a threshold; learned "
        "methods' metadata carry their checkpoint's validation threshold and the report a calibrated F; "
        "the protocol scores SWA, and a checkpoint trained before the averages (every shipped one) "
        "scores with its last iterate as before; train-set and export keep the last iterate and SWA; "
        "TargetFolderError moved to assets.types; bench/mjcf.py and world/target_report.py are "
        "presentation (they run in no scene); a clearer refusal of a checkpoint without SWA",
        "checked": "harness recheck results/reference/test --sample 2 and "
        "harness recheck results/reference/novel --sample 2: 8 of 8 scene-tasks bit for bit "
        "(only newer: the code digest and each method's meta.weights and meta.threshold); rechecked "
        "at each of the sitting's four digests",
    },
    "c54c2e72c72cb80e": {
        "same_as": "3539ff5eeb8e3d7a",
        "change": "every network names the head input that carries the environment (context) and its "
        "head reads it through one method (the same numbers); LearnedMethod.context_reliance; "
        "frozen_cloud shared by noise and reliance; OrderedRunner's cores per item; the leaderboard's "
        "seed rows and metrics.seed_difference and holm; `all` and `learned` as method keywords",
        "checked": "harness recheck results/reference/test --sample 2 and "
        "harness recheck results/reference/novel --sample 2: 8 of 8 scene-tasks bit for bit "
        "(only newer: the code digest and each method's meta.weights)",
    },
    "3539ff5eeb8e3d7a": {
        "same_as": "224b7779f3fb92e3",
        "change": "cache and result writes through harness.io's per-process temporary names; training "
        "keeps weight averages and records its threads; checkpoints say which weights they score with "
        "(the last iterate, as before) and method metadata names them; the dataset cloud cache is "
        "built in claimed order; labelled_scores factored out of evaluate_scene; the bench package; "
        "the released code's two switches of the full model, off in the paper's configs",
        "checked": "harness recheck results/reference/test --sample 2 and "
        "harness recheck results/reference/novel --sample 2: 8 of 8 scene-tasks bit for bit "
        "(only newer: the code digest and each method's meta.weights)",
    },
}
"""Digest after a change -> ``same_as`` (the digest before it), ``change`` and ``checked``."""


def accepted(digest: str) -> set[str]:
    """``digest`` and every digest it was declared equivalent to, transitively."""
    out = {digest}
    while digest in EQUIVALENT and EQUIVALENT[digest]["same_as"] not in out:
        digest = EQUIVALENT[digest]["same_as"]
        out.add(digest)
    return out
