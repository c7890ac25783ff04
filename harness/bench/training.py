"""Speed of the learned methods on the CPU (or GPU): the Methods section of ``python -m harness bench``
(:func:`run`) and ``harness bench --only training`` (:func:`training_comparison`).

Measures, on synthetic scenes of 10 000 points (no simulation):

- training samples per second of each learned method at the ``cpu`` profile's scale (paper
  architecture, batches of 10 triplets / 30 samples), on 1 and on 2 threads, eager and through
  ``torch.compile`` (:func:`methods.training.compile_wanted`) in the same run, compiling excluded;
- dense scoring time of one scene of 10 000 points (every point scored, one call) per method,
  on the evaluation path from before the speed-up and on today's, side by side;
- the speed-up of the cached grouping over a deliberately naive PointNet++ (python FPS loop and
  cdist ball query inside the forward pass) on the same batch, forward + backward.

The naive reference (:func:`naive_grouping`, :class:`NaiveBackbone`) lives here and in the
tests only: it shows what the cache buys and checks that the cached forward is the same function.

The figures, with the command and the machine, are in results/BENCHMARKS.md (section Methods,
:func:`methods_markdown`, and the training section between its markers, :func:`training_markdown`).
"""

from __future__ import annotations

import json as json_module
import resource
import sys
import time
from typing import Any

import numpy as np
import torch
from torch import Tensor

from harness.bench import markers
from harness.provenance import machine
from harness.world.observation import (
    SEGMENT_OCCLUDER,
    SEGMENT_TARGET_BODY,
    SEGMENT_TARGET_MOVABLE,
    Observation,
)
from methods.backbone import PAPER_BACKBONE, BackboneConfig, GroupingBatch, PointNet2Seg

LEARNED = ("w2a", "w2a_r", "o2o", "o2o_m", "ours_no_of", "ours_no_cl", "ours")

TRAINING_BEGIN, TRAINING_END = markers("training")


# ---------------------------------------------------------------------------------------------
# The naive reference


def _naive_fps(xyz: Tensor, n: int) -> Tensor:
    """Furthest point sampling from point 0 with a python loop (the textbook algorithm)."""
    if n >= len(xyz):
        return torch.arange(len(xyz))
    chosen = torch.zeros(n, dtype=torch.long)
    dist = torch.full((len(xyz),), float("inf"), dtype=xyz.dtype)
    for i in range(1, n):
        dist = torch.minimum(dist, ((xyz - xyz[chosen[i - 1]]) ** 2).sum(dim=1))
        chosen[i] = torch.argmax(dist)
    return chosen


def naive_grouping(xyz: Tensor, config: BackboneConfig = PAPER_BACKBONE) -> GroupingBatch:
    """The grouping of one cloud (N, 3) computed with torch ops only, as a batch of one.

    FPS by :func:`_naive_fps`; ball query by cdist: the ``nsample`` nearest within the radius,
    padded with the nearest; 3-NN by cdist and topk. Same definition as
    :func:`methods.backbone.precompute_grouping`.
    """
    pts = [xyz.double()]
    centroids, neighbours, interp_index, interp_weight = [], [], [], []
    for level in config.sa:
        prev = pts[-1]
        cent = _naive_fps(prev, min(level.npoint, len(prev)))
        centres = prev[cent]
        d = torch.cdist(centres, prev)
        k = min(level.nsample, len(prev))
        dist, idx = d.topk(k, dim=1, largest=False)
        idx = torch.where(dist < level.radius, idx, idx[:, :1])
        if k < level.nsample:
            idx = torch.cat([idx, idx[:, :1].expand(-1, level.nsample - k)], dim=1)
        centroids.append(cent[None])
        neighbours.append(idx[None])
        pts.append(centres)
    for fine, coarse in zip(pts[:-1], pts[1:], strict=True):
        k = min(3, len(coarse))
        dist, idx = torch.cdist(fine, coarse).topk(k, dim=1, largest=False)
        recip = 1.0 / (dist + 1e-8)
        weight = recip / recip.sum(dim=1, keepdim=True)
        if k < 3:
            idx = torch.cat([idx, idx[:, :1].expand(-1, 3 - k)], dim=1)
            weight = torch.cat([weight, torch.zeros(len(fine), 3 - k, dtype=weight.dtype)], dim=1)
        interp_index.append(idx[None])
        interp_weight.append(weight.float()[None])
    return GroupingBatch(centroids, neighbours, interp_index, interp_weight)


class NaiveBackbone(torch.nn.Module):
    """A :class:`PointNet2Seg` whose sampling and grouping run inside every forward pass."""

    def __init__(self, net: PointNet2Seg):
        super().__init__()
        self.net = net

    def forward(self, xyz: Tensor, query: tuple[Tensor, Tensor] | None = None) -> Tensor:
        """Group each cloud (naively), then run the same network."""
        groups = [naive_grouping(c, self.net.config) for c in xyz]
        batch = GroupingBatch(
            *[
                [
                    torch.cat([getattr(g, name)[i] for g in groups])
                    for i in range(len(getattr(groups[0], name)))
                ]
                for name in ("centroids", "neighbours", "interp_index", "interp_weight")
            ]
        )
        return self.net(xyz, batch, query)


# ---------------------------------------------------------------------------------------------
# Synthetic scenes


def synthetic_observation(seed: int, n: int = 10_000, *, extra: bool = False) -> Observation:
    """A cabinet front (plane x = 0, two doors) with occluders in front; exactly ``n`` points."""
    g = np.random.default_rng(seed)
    n_occ = n * 3 // 10
    n_extra = n // 20 if extra else 0
    n_target = n - n_occ - n_extra
    ty, tz = g.uniform(-0.5, 0.5, n_target), g.uniform(0.0, 1.0, n_target)
    parts = [np.stack([g.normal(0, 0.003, n_target), ty, tz], axis=1)]
    parts.append(np.array([-0.5, g.uniform(-0.3, 0.3), 0.2]) + g.uniform(-0.15, 0.15, size=(n_occ, 3)))
    if extra:
        parts.append(np.array([-0.5, 1.6, 0.2]) + g.uniform(-0.1, 0.1, size=(n_extra, 3)))
    xyz = np.concatenate(parts).astype(np.float32)
    link = np.full(n, -1, dtype=np.int16)
    link[:n_target] = np.where(ty < 0, 1, 2)
    link[:50] = 0
    segment = np.full(n, SEGMENT_OCCLUDER, dtype=np.int8)
    segment[:n_target] = SEGMENT_TARGET_MOVABLE
    segment[:50] = SEGMENT_TARGET_BODY
    occluder = np.where(link < 0, 0, -1).astype(np.int16)
    normal = np.tile(np.array([[-1.0, 0.0, 0.0]], dtype=np.float32), (n, 1))
    return Observation(
        xyz=xyz,
        normal=normal,
        segment=segment,
        link=link,
        occluder=occluder,
        link_names=("body", "door_l", "door_r"),
    )


def synthetic_training_data(n_scenes: int = 40, per_scene: int = 1, n: int = 10_000, seed: int = 0):
    """TrainingData of triplets on :func:`synthetic_observation` scenes (labels: p above a plane)."""
    from methods.data import ROLE_ANCHOR, ROLE_NEGATIVE, ROLE_POSITIVE, SampleTable, make_cloud, split

    g = np.random.default_rng(seed)
    clouds, rows = [], {k: [] for k in ("cloud", "point", "robot", "label", "triplet", "role", "group")}
    for s in range(n_scenes):
        obs = synthetic_observation(seed + s, n)
        base = len(clouds)
        for o in (obs, synthetic_observation(seed + s, n, extra=True)):
            clouds.append(make_cloud(f"bench{s}", o.xyz, o.on_target, num_points=n)[0])
        movable = np.flatnonzero(obs.movable)
        for _ in range(per_scene):
            r = np.array([-2.5, g.uniform(-0.6, 0.6), 0.0])
            p = int(g.choice(movable))
            q = int(g.choice(movable[obs.link[movable] != obs.link[p]]))
            p_pos = int(np.argmin(np.linalg.norm(clouds[base + 1].xyz - obs.xyz[p], axis=1)))
            for role, c, pt, lab in (
                (ROLE_ANCHOR, base, p, p),
                (ROLE_POSITIVE, base + 1, p_pos, p),
                (ROLE_NEGATIVE, base, q, q),
            ):
                for key, value in (
                    ("cloud", c),
                    ("point", pt),
                    ("robot", r),
                    ("label", float(obs.xyz[lab, 2] > 0.5)),
                    ("triplet", len(rows["triplet"]) // 3),
                    ("role", role),
                    ("group", s),
                ):
                    rows[key].append(value)
    table = SampleTable(
        cloud=np.array(rows["cloud"]),
        point=np.array(rows["point"]),
        robot=np.array(rows["robot"]),
        label=np.array(rows["label"], dtype=np.float32),
        triplet=np.array(rows["triplet"]),
        role=np.array(rows["role"], dtype=np.int8),
        group=np.array(rows["group"]),
    )
    return split(clouds, table, seed=seed, val_fraction=0.0, info={"data": []})


# ---------------------------------------------------------------------------------------------
# Measurements


def _time(fn, repeats: int) -> float:
    """Best wall time of ``repeats`` calls after one warm-up call."""
    fn()
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def grouping_speedup(*, clouds: int = 2, n: int = 10_000, repeats: int = 2) -> dict[str, Any]:
    """Forward + backward of the paper backbone on the same batch: cached grouping vs naive."""
    from methods.backbone import precompute_grouping, stack_groupings

    xyz_np = [synthetic_observation(s, n).xyz for s in range(clouds)]
    centred = [x - (x.min(0) + x.max(0)) / 2 for x in xyz_np]
    xyz = torch.from_numpy(np.stack(centred))
    torch.manual_seed(0)
    net = PointNet2Seg(PAPER_BACKBONE)
    query = (torch.arange(clouds).repeat_interleave(3), torch.arange(3 * clouds) * 97)
    start = time.perf_counter()
    groupings = [precompute_grouping(c) for c in centred]
    grouping_s = (time.perf_counter() - start) / clouds
    batch = stack_groupings(groupings)
    naive = NaiveBackbone(net)

    def cached_step() -> None:
        net(xyz, batch, query).sum().backward()

    def naive_step() -> None:
        naive(xyz, query).sum().backward()

    cached = _time(cached_step, repeats)
    slow = _time(naive_step, repeats)
    return {
        "clouds": clouds,
        "points": n,
        "cached_s": round(cached, 4),
        "naive_s": round(slow, 4),
        "speedup": round(slow / cached, 2),
        "precompute_grouping_s_per_cloud": round(grouping_s, 4),
    }


def _robot_surface_note() -> str:
    try:
        from methods.o2o import robot_surface_points

        robot_surface_points()
        return "panda"
    except Exception as exc:  # no SAPIEN / no cache: fall back to a stand-in of the same size
        import methods.o2o as o2o

        g = np.random.default_rng(0)
        pts = g.uniform([-0.1, -0.1, 0.0], [0.1, 0.1, 1.0], size=(1000, 3)).astype(np.float32)
        o2o.robot_surface_points = lambda n=1000: pts[:n]
        return f"stand-in box ({type(exc).__name__})"


def training_speed(
    method_name: str,
    data,
    *,
    threads: int,
    iterations: int,
    batch_triplets: int = 10,
    device: str = "cpu",
    compiled: bool = False,
) -> float:
    """Training samples per second of one method (a full step: collate, forward, loss, backward, Adam).

    ``compiled``: the network runs through ``torch.compile`` as :func:`methods.training.fit_data`
    runs it; the two warm-up steps, where it compiles, are not timed.
    """
    from methods import training
    from methods.data import collate, epoch_batches
    from methods.registry import method_class

    torch.set_num_threads(threads)
    cls = method_class(method_name)
    torch.manual_seed(0)
    net = cls.net_class.build(cls.default_model_config(), fresh=True).to(device)
    optimiser = torch.optim.Adam(net.parameters(), lr=1e-3, weight_decay=1e-5)
    warm_up = 2 if compiled else 1
    batches = epoch_batches(
        data, triplets=True, batch_triplets=batch_triplets, epoch=0, seed=0, iterations=iterations + warm_up
    )
    module = training.compiled(net) if compiled else net

    def step(rows: np.ndarray) -> None:
        scene, samples = collate(data, rows, device, triplets=True)
        loss, _ = net.loss(module(scene, samples), samples)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()

    net.train()
    for rows in batches[:warm_up]:
        step(rows)
    start = time.perf_counter()
    count = 0
    for rows in batches[warm_up:]:
        step(rows)
        count += len(rows)
    if device.startswith("cuda"):
        torch.cuda.synchronize()
    return count / (time.perf_counter() - start)


def scoring_time(
    method_name: str, obs: Observation, *, threads: int = 1, device: str = "cpu", reference: bool = False
) -> tuple[float, np.ndarray]:
    """(seconds, scores) of scoring every point of ``obs`` in one call (untrained weights, eval mode).

    ``reference`` scores on the evaluation path from before the speed-up
    (:func:`methods.backbone.reference_eval`), with the same weights.
    """
    from contextlib import nullcontext

    from methods.backbone import reference_eval
    from methods.registry import method_class
    from methods.training import TrainConfig

    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        cls = method_class(method_name)
        torch.manual_seed(0)
        net = cls.net_class.build(cls.default_model_config(), fresh=True)
        method = cls(
            net, task="push", checkpoint={"config": {"train": TrainConfig().to_dict()}}, device=device
        )
        robot = np.array([-2.5, 0.3, 0.0])
        with reference_eval() if reference else nullcontext():
            start = time.perf_counter()
            scores = method.score(obs, robot, "push", np.arange(len(obs)))
            return time.perf_counter() - start, scores
    finally:
        torch.set_num_threads(previous)


def dense_scoring(obs: Observation, methods: tuple[str, ...], threads: tuple[int, ...], device: str):
    """Seconds of dense scoring on the path before the speed-up and on today's, side by side.

    Per method and thread count: ``before`` and ``after`` seconds, their ratio, and the largest
    difference between the two paths' scores (the same untrained weights).
    """
    out: dict[str, dict[str, Any]] = {}
    for m in methods:
        row: dict[str, Any] = {}
        for t in threads:
            before, ref = scoring_time(m, obs, threads=t, device=device, reference=True)
            after, fast = scoring_time(m, obs, threads=t, device=device)
            row[str(t)] = {
                "before_s": round(before, 3),
                "after_s": round(after, 3),
                "ratio": round(before / after, 2),
                "max_score_difference": float(np.max(np.abs(ref - fast))),
            }
        out[m] = row
    return out


def training_comparison(
    methods: tuple[str, ...], threads: tuple[int, ...], *, iterations: int, device: str = "cpu"
) -> dict[str, Any]:
    """Training samples/s of each method and thread count, eager then compiled, one after the other.

    ``training_samples_per_s`` (eager) and ``training_samples_per_s_compiled`` (empty when no
    compiler is found, :func:`methods.training.compiler_found`): {method: {threads: samples/s}}.
    """
    from methods.training import compiler_found

    data = synthetic_training_data()
    out: dict[str, Any] = {"training_samples_per_s": {}, "training_samples_per_s_compiled": {}}
    with_compiler = compiler_found(torch.device(device))
    for m in methods:
        for key, compiled in (("", False), ("_compiled", True)):
            if compiled and not with_compiler:
                continue
            out["training_samples_per_s" + key][m] = {
                str(t): round(
                    training_speed(
                        m, data, threads=t, iterations=iterations, device=device, compiled=compiled
                    ),
                    3,
                )
                for t in threads
            }
    return out


def run(
    json: bool = False,
    *,
    iterations: int = 2,
    threads: tuple[int, ...] = (1, 2),
    methods: tuple[str, ...] = LEARNED,
    device: str = "cpu",
) -> dict[str, Any]:
    """Measure everything (module docstring); print a table (or JSON) and return the numbers."""
    previous_threads = torch.get_num_threads()
    result: dict[str, Any] = {"device": device, "torch": torch.__version__, "iterations": iterations}
    try:
        torch.set_num_threads(1)
        result["robot_surface"] = _robot_surface_note()
        result["grouping"] = grouping_speedup()
        result.update(training_comparison(methods, threads, iterations=iterations, device=device))
        obs = synthetic_observation(99)
        result["dense_scoring"] = dense_scoring(obs, methods, threads, device)
        result["max_rss_mib"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)
    finally:
        torch.set_num_threads(previous_threads)
    if json:
        print(json_module.dumps(result, indent=2))
    else:
        _print_table(result)
    return result


def _print_table(result: dict[str, Any]) -> None:
    out = sys.stdout
    g = result["grouping"]
    print(
        f"device {result['device']}, torch {result['torch']}, robot surface: {result['robot_surface']}",
        file=out,
    )
    print(
        f"backbone fwd+bwd, {g['clouds']} clouds x {g['points']} points: cached {g['cached_s']} s, "
        f"naive {g['naive_s']} s, speed-up x{g['speedup']} (grouping precompute "
        f"{g['precompute_grouping_s_per_cloud']} s/cloud)",
        file=out,
    )
    threads = next(iter(result["training_samples_per_s"].values())).keys()
    print(
        f"{'method':<11} "
        + " ".join(f"{'samples/s ' + t + 't':>14}" for t in threads)
        + f" {'dense 10k s ' + max(threads) + 't':>15}",
        file=out,
    )
    for m, speeds in result["training_samples_per_s"].items():
        print(
            f"{m:<11} "
            + " ".join(f"{speeds[t]:>14}" for t in threads)
            + f" {result['dense_scoring'][m][max(threads)]['after_s']:>12}",
            file=out,
        )
    print(f"peak RSS {result['max_rss_mib']} MiB", file=out)


# ---------------------------------------------------------------------------------------------
# The sections of results/BENCHMARKS.md


def methods_markdown(m: dict[str, Any]) -> list[str]:
    """The Methods section: training speed, and dense scoring before and after the speed-up."""
    if "error" in m:
        return ["## Methods", "", m["error"], ""]
    g = m["grouping"]
    lines = [
        "## Methods",
        "",
        f"Device {m['device']}, torch {m['torch']}; synthetic scenes of 10 000 points. Backbone forward + "
        f"backward on {g['clouds']} clouds: cached grouping {g['cached_s']} s, naive {g['naive_s']} s "
        f"({g['speedup']}x); grouping precompute {g['precompute_grouping_s_per_cloud']} s per cloud. "
        f"Peak RSS {m['max_rss_mib']} MiB.",
        "",
    ]
    lines += training_table(m)
    dense = m["dense_scoring"]
    threads = list(next(iter(dense.values())).keys())
    lines += [
        "",
        "Dense scoring of every point of one 10 000-point scene, one call: the evaluation path from "
        "before the speed-up (`methods.backbone.reference_eval`) and today's, the same weights, in "
        "the same run; the last column is the largest difference between their scores.",
        "",
        "| method | "
        + " | ".join(f"before {t}t | after {t}t | ratio {t}t" for t in threads)
        + " | max diff |",
        "|---|" + "---|---|---|" * len(threads) + "---|",
    ]
    for name, row in dense.items():
        cells = " | ".join(
            f"{row[t]['before_s']:.2f} s | {row[t]['after_s']:.2f} s | {row[t]['ratio']:.2f}x"
            for t in threads
        )
        diff = max(row[t]["max_score_difference"] for t in threads)
        lines.append(f"| {name} | {cells} | {diff:.1e} |")
    return [*lines, ""]


def training_table(m: dict[str, Any]) -> list[str]:
    """Training samples/s per method and thread count, eager and compiled side by side when measured."""
    lines: list[str] = []
    speeds = m["training_samples_per_s"]
    compiled = m.get("training_samples_per_s_compiled") or {}
    threads = list(next(iter(speeds.values())).keys())
    if compiled:
        lines += [
            "Training samples per second, eager and through `torch.compile` (what `harness train` uses "
            "where a C++ compiler is found), measured one after the other in this run, compiling "
            "excluded; the ratio is compiled over eager step time:",
            "",
            "| method | " + " | ".join(f"eager {t}t | compiled {t}t | ratio {t}t" for t in threads) + " |",
            "|---|" + "---|---|---|" * len(threads),
        ]
        for name, v in speeds.items():
            c = compiled[name]
            cells = " | ".join(f"{v[t]} | {c[t]} | {v[t] / c[t]:.2f}x" for t in threads)
            lines.append(f"| {name} | {cells} |")
    else:
        lines += [
            "Training samples per second (eager; no C++ compiler found for `torch.compile`):",
            "",
            "| method | " + " | ".join(f"{t} thread{'s' if t != '1' else ''}" for t in threads) + " |",
            "|---|" + "---|" * len(threads),
        ]
        lines += [f"| {n} | " + " | ".join(str(v[t]) for t in threads) + " |" for n, v in speeds.items()]
    return lines


def training_markdown(m: dict[str, Any], command: str) -> str:
    """The BENCHMARKS.md section of ``--only training``: the training step, eager and compiled."""
    lines = [
        TRAINING_BEGIN,
        "## Training step: eager and torch.compile",
        "",
        f"Command: `{command}`  ",
        f"Machine: {machine()}; torch {m['torch']}; load average {m['load_average']} (before, after); "
        f"generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
        "",
        f"Synthetic training data of 10 000-point clouds, the paper's batch (10 triplets, 30 samples), "
        f"{m['iterations']} timed steps per cell after the warm-up.",
        "",
        *training_table(m),
        "",
        TRAINING_END,
    ]
    return "\n".join(lines)
