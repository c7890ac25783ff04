"""Processes that share one cache and one output folder build the same files at once and all succeed.

Several fresh processes (not threads) build scene 0 of the smoke scenario into one empty asset
cache (``ENVAWARE_CACHE``) at the same moment: its world (target folders, occluder parts and
coarse pieces in the cache), its spec and cloud (saved to one shared path) and the cloud's
grouping cache (one shared path, as two trainings on one dataset write it); then the same writers
again and again into new shared entries, so that their writes of one file overlap many times.
Each round starts from an empty cache; every process must succeed and every file must come out
identical. One round of 80 writes per entry failed on the code before harness.io's per-process
names three times in three (at entry 3, 6 and 19); 30 writes had failed one time in two.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.conftest import ROOT

pytestmark = [pytest.mark.sim, pytest.mark.integration]

WORKER = """
import hashlib, json, os, sys, time
from pathlib import Path

from harness.assets import library
from harness.assets.targets import target_folder
from harness.evaluation.frozen import load_benchmark
from harness.world.scene import scene_spec
from methods.backbone import PAPER_BACKBONE
from methods.data import make_cloud

shared, me, iterations = Path(sys.argv[1]), sys.argv[2], int(sys.argv[4])
(shared / f"ready-{me}").touch()
while not (shared / "go").exists():  # start together: every process writes the same files at once
    time.sleep(0.005)
spec, world = scene_spec(load_benchmark(sys.argv[3]), 0, keep_world=True)
obs = world.observe()
spec.save(shared / "out" / "spec.json")
obs.save(shared / "out" / "cloud.npz")
make_cloud("s0", obs.xyz, obs.on_target, num_points=1024, config=PAPER_BACKBONE,
           cache=shared / "out" / "cache" / "s0.grouping-n1024.npz")
# Then the same writers again and again, each time into a new shared entry, so that the processes'
# writes of one entry overlap many times (a scene build alone writes each entry once).
t = spec.target
for i in range(iterations):
    os.environ["ENVAWARE_CACHE"] = str(shared / "again" / str(i) / "cache")
    target_folder(t.category, t.shape_id, shared / "again" / str(i) / "targets", scale=t.scale)
    for o in spec.occluders:
        library.occluder_part_files(library.fine_occluder_shape(o.category, o.shape_id))
        library.occluder_shape(o.category, o.shape_id)
    spec.save(shared / "again" / str(i) / "spec.json")
    obs.save(shared / "again" / str(i) / "cloud.npz")
    make_cloud("s0", obs.xyz, obs.on_target, num_points=256, config=PAPER_BACKBONE,
               cache=shared / "again" / str(i) / "s0.grouping-n256.npz")
files = {}
for root in (shared / "cache", shared / "out", shared / "again"):
    for path in sorted(root.rglob("*")):
        if path.is_file():
            files[path.relative_to(shared).as_posix()] = hashlib.sha256(path.read_bytes()).hexdigest()
print("FILES " + json.dumps(files))
"""

PROCESSES = 3
ROUNDS = 1
ITERATIONS = 80


def _round(shared: Path) -> list[dict[str, str]]:
    (shared / "out").mkdir(parents=True)
    env = {**__import__("os").environ, "ENVAWARE_CACHE": str(shared / "cache"), "OMP_NUM_THREADS": "1"}
    scenario = str(ROOT / "scenarios" / "smoke.yaml")
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", WORKER, str(shared), str(i), scenario, str(ITERATIONS)],
            cwd=ROOT,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(PROCESSES)
    ]
    deadline = time.monotonic() + 300
    while len(list(shared.glob("ready-*"))) < PROCESSES and time.monotonic() < deadline:
        if any(p.poll() is not None for p in procs):
            break
        time.sleep(0.05)
    (shared / "go").touch()
    results = []
    for p in procs:
        out, err = p.communicate(timeout=600)
        assert p.returncode == 0, err[-3000:]
        results.append(json.loads(re.search(r"^FILES (.*)$", out, re.M).group(1)))
    return results


def test_processes_building_one_scene_into_one_empty_cache_all_succeed_with_identical_files(tmp_path):
    rounds = [_round(tmp_path / f"round{r}") for r in range(ROUNDS)]
    first = rounds[0][0]
    kinds = {name.split("/")[1] for name in first}
    # the world's cache entries and the shared outputs are all there
    assert {"occluder_parts", "spec.json", "cloud.npz", "cache", "0"} <= kinds, sorted(kinds)
    assert len({n.split("/")[1] for n in first if n.startswith("again/")}) == ITERATIONS
    for files in (f for r in rounds for f in r):
        assert files == first
    assert not [n for n in first if ".tmp" in n]  # no temporary file left behind
