"""Synthetic scenes, samples and tiny model configs for the method tests (no simulation)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from harness.world.observation import (
    SEGMENT_OCCLUDER,
    SEGMENT_TARGET_BODY,
    SEGMENT_TARGET_MOVABLE,
    Observation,
)
from methods.backbone import BackboneConfig, SALevel
from methods.data import (
    ROLE_ANCHOR,
    ROLE_NEGATIVE,
    ROLE_POSITIVE,
    Cloud,
    SampleTable,
    TrainingData,
    make_cloud,
)

TINY_BACKBONE = BackboneConfig(
    sa=(SALevel(64, 0.25, 16, (16, 16, 32)), SALevel(16, 0.5, 16, (32, 32, 32))),
    fp=((32, 32), (32, 32)),
    feat_dim=32,
)
"""A narrow two-level PointNet++ so that fitting tests take seconds, not minutes."""


def tiny_model_config(method_name: str) -> dict:
    """The method's default model config with narrow widths."""
    from methods.registry import method_class

    config = method_class(method_name).default_model_config()
    config["backbone"] = TINY_BACKBONE.to_dict()
    for key in ("dim", "robot_dim", "hidden", "pool_hidden"):
        if key in config:
            config[key] = 32
    if "robot_backbone" in config:
        config["robot_backbone"] = BackboneConfig(
            sa=(SALevel(32, 0.3, 8, (16, 32)), SALevel(8, 0.6, 8, (32, 32))), fp=((32,), (32,)), feat_dim=32
        ).to_dict()
        config["robot_points"] = 64
    if "k" in config:
        config["k"] = 16
        config["encoder_conv"] = [16, 32, 64]
        config["encoder_fc"] = [64, 32]
    return config


def synthetic_robot(n: int = 64) -> np.ndarray:
    """A stand-in robot: points on a 0.2 x 0.2 x 0.8 box standing on its base (robot base frame)."""
    g = np.random.default_rng(7)
    pts = g.uniform([-0.1, -0.1, 0.0], [0.1, 0.1, 0.8], size=(n, 3))
    return pts.astype(np.float32)


def synthetic_observation(
    seed: int, *, n_target: int = 160, n_occluder: int = 64, extra: bool = False
) -> Observation:
    """A cabinet front (plane x = 0, two doors) with a box occluder in front; ``extra`` adds a far one."""
    g = np.random.default_rng(seed)
    ty = g.uniform(-0.5, 0.5, n_target)
    tz = g.uniform(0.0, 1.0, n_target)
    target = np.stack([g.normal(0, 0.005, n_target), ty, tz], axis=1)
    centre = np.array([-0.5, g.uniform(-0.3, 0.3), 0.2])
    occ = centre + g.uniform(-0.1, 0.1, size=(n_occluder, 3))
    parts = [target, occ]
    occluder = [np.full(n_target, -1), np.zeros(n_occluder)]
    if extra:
        parts.append(np.array([-0.5, 1.6, 0.2]) + g.uniform(-0.1, 0.1, size=(32, 3)))
        occluder.append(np.ones(32))
    xyz = np.concatenate(parts).astype(np.float32)
    n = len(xyz)
    link = np.full(n, -1, dtype=np.int16)
    link[:n_target] = np.where(ty < 0, 1, 2)
    segment = np.full(n, SEGMENT_OCCLUDER, dtype=np.int8)
    segment[:n_target] = SEGMENT_TARGET_MOVABLE
    segment[:8] = SEGMENT_TARGET_BODY
    link[:8] = 0
    normal = np.tile(np.array([[-1.0, 0.0, 0.0]], dtype=np.float32), (n, 1))
    return Observation(
        xyz=xyz,
        normal=normal,
        segment=segment,
        link=link,
        occluder=np.concatenate(occluder).astype(np.int16),
        link_names=("body", "door_l", "door_r"),
    )


def label_of(p: np.ndarray, robot: np.ndarray | None) -> float:
    """The separable rule: p above a plane; with a robot the plane tilts with R's side (linear in p, R)."""
    if robot is None:
        return float(p[2] > 0.5)
    return float(p[2] - 0.5 + robot[1] > 0.0)


def synthetic_data(
    n_scenes: int = 6, per_scene: int = 6, *, robot: bool = True, config=TINY_BACKBONE, seed: int = 0
) -> TrainingData:
    """Triplets on synthetic scenes: anchor, positive (extra far occluder), negative (other door)."""
    g = np.random.default_rng(seed)
    clouds: list[Cloud] = []
    rows: dict[str, list] = {k: [] for k in ("cloud", "point", "robot", "label", "triplet", "role", "group")}
    triplet = 0
    for s in range(n_scenes):
        obs = synthetic_observation(100 + s)
        pos_obs = synthetic_observation(100 + s, extra=True)
        base = len(clouds)
        for o in (obs, pos_obs):
            cloud, _ = make_cloud(f"s{s}", o.xyz, o.on_target, num_points=224, config=config)
            clouds.append(cloud)
        movable = np.flatnonzero(obs.movable)
        for _ in range(per_scene):
            r = np.array([-2.5, g.uniform(-0.6, 0.6), 0.0]) if robot else None
            p = int(g.choice(movable))
            side = obs.link[p]
            q = int(g.choice(movable[obs.link[movable] != side]))
            # the positive cloud is resampled on its own: its copy of p has another index
            p_pos = int(np.argmin(np.linalg.norm(clouds[base + 1].xyz - clouds[base].xyz[p], axis=1)))
            for role, c, point in (
                (ROLE_ANCHOR, base, p),
                (ROLE_POSITIVE, base + 1, p_pos),
                (ROLE_NEGATIVE, base, q),
            ):
                rows["cloud"].append(c)
                rows["point"].append(point)
                rows["robot"].append(r if r is not None else np.full(3, np.nan))
                rows["label"].append(label_of(clouds[c].xyz[point], r))  # the positive copies the anchor's
                rows["triplet"].append(triplet)
                rows["role"].append(role)
                rows["group"].append(s)
            triplet += 1
    table = SampleTable(
        cloud=np.array(rows["cloud"]),
        point=np.array(rows["point"]),
        robot=np.array(rows["robot"], dtype=np.float64),
        label=np.array(rows["label"], dtype=np.float32),
        triplet=np.array(rows["triplet"]),
        role=np.array(rows["role"], dtype=np.int8),
        group=np.array(rows["group"]),
    )
    from methods.data import split

    return split(clouds, table, seed=seed, val_fraction=0.0, info={"data": [], "notes": ["synthetic"]})


@pytest.fixture(autouse=True)
def _one_thread():
    """Keep the tests on one thread (the machine is shared) and deterministic."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture
def fake_robot(monkeypatch):
    """O2O builds its robot from the synthetic stand-in instead of the Panda (no SAPIEN needed)."""
    import methods.o2o as o2o

    monkeypatch.setattr(o2o, "robot_surface_points", lambda n=64: synthetic_robot(n))
