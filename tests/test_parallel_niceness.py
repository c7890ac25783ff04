"""A local Ray run's workers keep the driver's niceness (Ray by default raises theirs by 15)."""

from __future__ import annotations

import os
import subprocess
import sys

from tests.conftest import ROOT

SCRIPT = """
import os
from harness.parallel import OrderedRunner

def niceness(item):
    return os.nice(0)

runner = OrderedRunner(niceness, (), workers=2)
try:
    print(os.nice(0), sorted({n for _, n, _ in runner.results([0, 1, 2, 3])}))
finally:
    runner.close()
"""


def test_local_ray_workers_keep_the_drivers_niceness():
    env = {k: v for k, v in os.environ.items() if k not in ("RAY_ADDRESS", "RAY_worker_niceness")}
    out = subprocess.run(
        ["nice", "-n", "3", sys.executable, "-c", SCRIPT],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    driver, workers = out.stdout.strip().splitlines()[-1].split(" ", 1)
    assert workers == f"[{driver}]", out.stdout
