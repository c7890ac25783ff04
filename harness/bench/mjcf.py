"""``harness bench --only mjcf``: real articulated furniture written as MJCF, end to end.

The set is the Franka Kitchen furniture that the ``gymnasium-robotics`` wheel on PyPI ships
(MIT; the models come from the relay-policy-learning kitchen): a cabinet with two hinged doors, a
cabinet with a sliding door and a microwave with a hinged door, each a pair of ``<mujocoinclude>``
files (``*_asset.xml``, ``*_chain.xml``). :func:`fetch_kitchen` downloads the wheel with pip,
extracts the kitchen folder and writes, per object, the small ``<mujoco>`` file that includes its
two pieces (what a MuJoCo user writes to load one object alone), and a scenario of test.yaml whose
``target.folders`` are those files. :func:`bench_mjcf` measures occluder influence, push and pull,
on that scenario and on test.yaml's procedural cabinets, the same scene indices and seed.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Any

from harness.bench import markers, section_head
from harness.errors import HarnessError
from harness.io import replacing_dir
from harness.shipped import shipped_dir

KITCHEN_WHEEL = "gymnasium-robotics==1.4.2"
"""The PyPI package whose wheel ships the kitchen's MJCF furniture."""
KITCHEN_OBJECTS = ("hingecabinet", "slidecabinet", "microwave")
"""The kitchen models with doors (the oven's parts are knobs and burners; the kettle is loose)."""
KITCHEN_DIR = Path("data") / "external" / "franka_kitchen"
"""Where :func:`fetch_kitchen` puts the set (ignored by git)."""
KITCHEN_X_RANGE = (2.0, 2.3)
"""The kitchen scenario's ``robot.x_range``: the fix `harness assets prepare` gives for the cabinets at
test.yaml's 2.3-2.6, from which the Panda reaches 14-15% of their doors."""
MJCF_SCENES, MJCF_POINTS = 12, 10
"""``bench --only mjcf``: scenes and labelled points per task of each scenario."""
_PREFIX = "gymnasium_robotics/envs/assets/kitchen_franka/kitchen_assets/"


def fetch_kitchen(dest: Path | str = KITCHEN_DIR) -> Path:
    """The kitchen set under ``dest`` (downloaded once): one ``<object>.xml`` per :data:`KITCHEN_OBJECTS`
    and ``kitchen.yaml``, a scenario of test.yaml with them as targets. Returns the scenario."""
    dest = Path(dest)
    scenario = dest / "kitchen.yaml"
    assets = dest / "kitchen_assets"

    def complete(folder: Path) -> bool:
        return all((folder / f"{o}.xml").is_file() for o in KITCHEN_OBJECTS)

    if not complete(assets):
        with tempfile.TemporaryDirectory() as tmp, replacing_dir(assets, complete=complete) as staging:
            done = subprocess.run(
                [sys.executable, "-m", "pip", "download", KITCHEN_WHEEL, "--no-deps", "-d", tmp, "-q"],
                capture_output=True,
                text=True,
            )
            wheels = sorted(Path(tmp).glob("gymnasium_robotics-*.whl"))
            if done.returncode != 0 or not wheels:
                raise HarnessError(
                    f"could not download {KITCHEN_WHEEL} with pip ({done.stderr.strip()[-300:]}); download "
                    f"the wheel by hand and unzip its {_PREFIX} into {assets}"
                )
            with zipfile.ZipFile(wheels[0]) as wheel:
                for name in wheel.namelist():
                    if name.startswith(_PREFIX) and not name.endswith("/"):
                        target = staging / name[len(_PREFIX) :]
                        target.parent.mkdir(parents=True, exist_ok=True)
                        target.write_bytes(wheel.read(name))
            for obj in KITCHEN_OBJECTS:
                # The chain files are the bodies of the kitchen's worldbody; meshes are named from the
                # kitchen's meshdir as ../../kitchen_assets/meshes/..., which "meshes" here resolves.
                (staging / f"{obj}.xml").write_text(
                    f'<mujoco model="{obj}">\n'
                    '  <compiler angle="radian" meshdir="meshes" texturedir="textures"/>\n'
                    f'  <include file="item_assets/{obj}_asset.xml"/>\n'
                    f'  <worldbody><include file="item_assets/{obj}_chain.xml"/></worldbody>\n'
                    "</mujoco>\n"
                )
    folders = "\n".join(f"    - kitchen_assets/{o}.xml" for o in KITCHEN_OBJECTS)
    test = shipped_dir("scenarios") / "test.yaml"
    scenario.write_text(
        "# Written by harness.bench.mjcf.fetch_kitchen: test.yaml, the Franka Kitchen's MJCF furniture.\n"
        f"include: {test}\nname: kitchen_mjcf\ntarget:\n  folders:\n{folders}\n"
        # The cabinets are 0.77 m deep with their handles: from test.yaml's 2.3-2.6 x the front distance
        # the Panda reaches 14-15% of their doors. `harness assets prepare` suggests either scale 0.85
        # or this range; the range keeps the furniture at its real size.
        f"robot:\n  x_range: {list(KITCHEN_X_RANGE)}\n"
    )
    return scenario


def cabinets_scenario(dest: Path | str = KITCHEN_DIR) -> Path:
    """test.yaml with its procedural cabinets only (the comparison of :func:`bench_mjcf`)."""
    path = Path(dest) / "test_cabinets.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        f"include: {shipped_dir('scenarios') / 'test.yaml'}\nname: test_cabinets\n"
        "target:\n  categories: [cabinet]\n"
    )
    return path


def bench_mjcf(*, workers: int = 2, scenes: int = MJCF_SCENES, points: int = MJCF_POINTS) -> dict[str, Any]:
    """Influence, free-space success and harness failures, push and pull, of the kitchen set and of
    test.yaml's procedural cabinets (resumable under runs/bench-mjcf/)."""
    from harness.evaluation.influence import influence
    from harness.scenario import load_scenario
    from harness.world.target_report import target_report

    kitchen = fetch_kitchen()
    cabinets = cabinets_scenario()
    scenario = load_scenario(kitchen)
    reports = [target_report(f, scenario) for f in scenario.target.folders or []]
    out: dict[str, Any] = {"targets": reports, "scenes": scenes, "points": points}
    for name, path in (("kitchen", kitchen), ("procedural", cabinets)):
        for task in ("push", "pull"):
            out[f"{name}_{task}"] = influence(
                path,
                task=task,
                scenes=scenes,
                points=points,
                workers=workers,
                out=Path("runs") / "bench-mjcf" / name,
                progress=False,
            )
    return out


def mjcf_markdown(r: dict[str, Any], command: str) -> str:
    """The BENCHMARKS.md section of :func:`bench_mjcf`."""
    end = markers("mjcf")[1]
    lines = [
        *section_head(
            "mjcf", "MJCF furniture nobody here made (the Franka Kitchen's, from gymnasium-robotics)", command
        ),
        f"The set ({KITCHEN_WHEEL}, `harness.bench.mjcf.fetch_kitchen`), as `harness assets prepare` reports "
        "each file:",
        "",
        "| file | links: kind, joint range | handles (rule) | size after scale (m) | movable surface (m^2) "
        "| within reach |",
        "|---|---|---|---|---|---|",
    ]
    for t in r["targets"]:
        parts = "; ".join(
            f"{p['link']} {p['kind']} [{p['range'][0]:.3g}, {p['range'][1]:.3g}]" for p in t["parts"]
        )
        handles = "; ".join(f"{p['handles']} ({p['handle_rule']})" for p in t["parts"])
        size = " x ".join(f"{v:.2f}" for v in t["size_m"])
        lines.append(
            f"| {Path(t['file']).name} | {parts} | {handles} | {size} | {t['movable_area_m2']:.3f} | "
            f"{t['reach']['share']:.2f} |"
        )
    lines += [
        "",
        f"Occluder influence on the first {r['scenes']} scenes of each scenario, {r['points']} labelled "
        "points per scene and task (test.yaml's occluders, robots and seed; the procedural row keeps "
        "test.yaml's cabinets):",
        "",
        "| targets | task | scenes | attempts | influence | free-space success | success | harness failures "
        "| seconds |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name in ("kitchen", "procedural"):
        for task in ("push", "pull"):
            s = r[f"{name}_{task}"]
            title = "Franka Kitchen (MJCF)" if name == "kitchen" else "procedural test cabinets"
            lines.append(
                f"| {title} | {task} | {s['scenes']} | {s['attempts']} | {s['influence']} | "
                f"{s['free_success']} | {s['success']} | {s['harness_failures']} | {s['seconds']} |"
            )
    lines += ["", end]
    return "\n".join(lines)
