"""The training data a method's ``fit`` reads: labelled samples and contrastive triplets.

A sample is one simulated interaction of a dataset (``harness collect``): the observed cloud of
its scene, the index of the interacted point in that cloud, the robot base R and the label. A
triplet is an anchor with its positive pair (the same attempt with an extra occluder that does
not change the label) and its negative pair (the same scene, cloud and R with the point drawn again
on another movable link, simulated like any interaction: docs/PROTOCOL.md section 7). The built-in
learned methods read the same records through :func:`methods.data.load_training_data`, which
adds resampling and cached grouping for the PointNet++ backbone; a plugin that needs neither
iterates here.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.errors import HarnessError
from harness.world.observation import Observation


@dataclass(frozen=True)
class Sample:
    """One labelled interaction, as a method sees it."""

    obs: Observation
    """The scene's observed cloud (world frame, metres; :class:`~harness.world.observation.Observation`)."""
    point: int
    """Index into ``obs`` of the interacted target point (the observed point nearest the simulated one)."""
    robot: np.ndarray | None
    """The robot base position R (3,), metres, world frame; None for flying-gripper data."""
    label: int
    """1 if the interaction succeeded, else 0."""
    pair: str
    """``anchor``, ``positive`` or ``negative`` (the contrastive pair kind of the record)."""
    reason: str
    """Why it failed (or ``success``), one of harness.interaction.record.REASONS."""


def _datasets(datasets: Sequence[str | Path], task: str):
    from harness.data.dataset import Dataset

    if not datasets:
        raise HarnessError("no dataset given: pass at least one dataset directory (harness collect)")
    for directory in datasets:
        ds = Dataset(directory)
        if ds.task != task:
            raise HarnessError(
                f"{directory}: dataset task is '{ds.task}', asked for '{task}'; pass a {task} dataset"
            )
        yield ds


def _sample(ds, row, cache: dict[str, Observation]) -> Sample:
    from harness.data.dataset import nearest_point

    if row.scene_key not in cache:
        if len(cache) >= 8:  # records come in unit (scene) order: a few clouds in memory at a time
            cache.pop(next(iter(cache)))
        cache[row.scene_key] = ds.observation(row.scene_key)
    obs = cache[row.scene_key]
    robot = None if row.robot is None else np.asarray(row.robot, dtype=np.float64).reshape(3)
    return Sample(
        obs=obs,
        point=nearest_point(obs, np.asarray(row.point)),
        robot=robot,
        label=int(row.label),
        pair=str(row.pair),
        reason=str(row.reason),
    )


def iter_samples(datasets: Sequence[str | Path], task: str) -> Iterator[Sample]:
    """Every simulated record of the datasets, in dataset and unit order (deterministic)."""
    for ds in _datasets(datasets, task):
        cache: dict[str, Observation] = {}
        for row in ds.records.itertuples(index=False):
            yield _sample(ds, row, cache)


def iter_triplets(datasets: Sequence[str | Path], task: str) -> Iterator[tuple[Sample, Sample, Sample]]:
    """(anchor, positive, negative) of every complete triplet of the datasets (deterministic order)."""
    for ds in _datasets(datasets, task):
        cache: dict[str, Observation] = {}
        for anchor, positive, negative in ds.triplets():
            yield tuple(_sample(ds, row, cache) for row in (anchor, positive, negative))
