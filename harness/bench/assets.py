"""``harness bench --only assets``: an outside mesh folder, scene 0 on first use, from the cache, and
``assets prepare``.

Each scene is built in a fresh process (:data:`_SCENE_TIMER`), so the time includes the start-up
and the occluder library's first use; ``assets prepare`` then decomposes the folder into an empty
cache.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from harness.bench import markers, section_head


def _copy_sources(src: Path, dst: Path, shapes: int | None) -> int:
    """Copy the first ``shapes`` shapes of a mesh folder (a URDF with its folder, or a mesh file)."""
    import shutil

    from harness.assets.occluders import mesh_directory_files

    files = mesh_directory_files(src)[:shapes]
    for f in files:
        rel = f.relative_to(src)
        if f.suffix.lower() == ".urdf":
            shutil.copytree(f.parent, dst / rel.parent, dirs_exist_ok=True)
        else:
            (dst / rel.parent).mkdir(parents=True, exist_ok=True)
            shutil.copy2(f, dst / rel)
    return len(files)


_SCENE_TIMER = """
import json, sys, time
t0 = time.perf_counter()
from harness.assets import library
from harness.scenario import load_scenario
from harness.world.scene import scene_spec
spent = [0.0]
def timed(fn):
    def wrapper(*args, **kwargs):
        t = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            spent[0] += time.perf_counter() - t
    return wrapper
library.occluder_shape = timed(library.occluder_shape)
library.occluder_candidates = timed(library.occluder_candidates)
scenario = load_scenario(sys.argv[1])
t1 = time.perf_counter()
spec, world = scene_spec(scenario, 0, keep_world=True)
world.observe()
print(json.dumps({"imports_s": t1 - t0, "scene_s": time.perf_counter() - t1, "assets_s": spent[0],
                  "drafts": spec.draft + 1, "settle_steps": world.timings.settle_steps}))
"""


def _timed_scene(scenario: Path | str, cache: Path) -> dict[str, float]:
    """Scene 0 of ``scenario`` in a fresh process: seconds in all, in the occluder library, drafts."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "ENVAWARE_CACHE": str(cache)}
    out = subprocess.run(
        [sys.executable, "-c", _SCENE_TIMER, str(scenario)], env=env, capture_output=True, text=True
    )
    if out.returncode != 0:
        raise RuntimeError(f"scene 0 of {scenario} failed: {out.stderr[-1000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def bench_assets(folder: str, *, shapes: int = 60, workers: int = 2) -> dict[str, Any]:
    """An outside mesh folder: scene 0 on first use and from the cache, and ``assets prepare``.

    Scene 0 of novel.yaml with its occluders from the folder's first ``shapes`` shapes is built by
    ``harness scene`` in a fresh process three times: with an empty decomposition cache, again
    with the cache it left, and with the procedural occluders (the baseline); each time includes
    the process start-up. Then ``assets prepare`` decomposes the subset and the whole folder,
    each into an empty cache, on ``workers`` workers.
    """
    import os
    import shutil
    import tempfile

    from harness.assets.prepare import prepare

    src = Path(folder)
    tmp = Path(tempfile.mkdtemp(prefix="envaware-assets-"))
    try:
        subset = tmp / "folder"
        copied = _copy_sources(src, subset, shapes)
        scenario = tmp / "outside.yaml"
        scenario.write_text(
            f"include: {Path('scenarios/novel.yaml').resolve()}\nname: outside_folder\n"
            f"occluders:\n  source: {{directory: {subset}}}\n"
        )
        out: dict[str, Any] = {"folder": str(src), "shapes": copied, "workers": workers}
        out["scene_first_use"] = _timed_scene(scenario, tmp / "cache_scene")
        out["scene_cached"] = _timed_scene(scenario, tmp / "cache_scene")
        out["scene_procedural"] = _timed_scene("scenarios/novel.yaml", tmp / "cache_procedural")
        previous = os.environ.get("ENVAWARE_CACHE")
        try:
            os.environ["ENVAWARE_CACHE"] = str(tmp / "cache_prepare")
            out["prepare_subset"] = prepare(subset, workers=workers, progress=False)
            os.environ["ENVAWARE_CACHE"] = str(tmp / "cache_prepare_all")
            out["prepare_all"] = prepare(src, workers=workers, progress=False)
        finally:
            if previous is None:
                os.environ.pop("ENVAWARE_CACHE", None)
            else:
                os.environ["ENVAWARE_CACHE"] = previous
        return out
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def assets_markdown(r: dict[str, Any], command: str) -> str:
    """The BENCHMARKS.md section of :func:`bench_assets`."""
    end = markers("assets")[1]
    lines = [
        *section_head(
            "assets",
            "An outside occluder folder (scene 0 on first use, from the cache, and `assets prepare`)",
            command,
        ),
        f"Scene 0 of scenarios/novel.yaml with its occluders from the first {r['shapes']} shapes of the "
        "folder, drawn, settled and observed in a fresh process; *occluder library* is the time spent "
        "indexing the folder and loading (decomposing) the drawn shapes, the rest is the scene itself "
        "(drafts that do not come to rest are settled again).",
        "",
        "| scene 0 | seconds (after imports) | occluder library | drafts | settle steps (kept draft) |",
        "|---|---|---|---|---|",
        *[
            f"| {name} | {t['scene_s']:.1f} | {t['assets_s']:.1f} | {t['drafts']} | {t['settle_steps']} |"
            for name, t in (
                ("outside folder, first use (empty cache)", r["scene_first_use"]),
                ("outside folder, from the cache", r["scene_cached"]),
                ("procedural occluders (the same scenario)", r["scene_procedural"]),
            )
        ],
        "",
        "| `assets prepare` (empty cache) | shapes | seconds | shapes/s | decomposed | convex as given "
        "| failed | unusable files |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, p in (("first shapes", r["prepare_subset"]), ("whole folder", r["prepare_all"])):
        c = p["counts"]
        rate = p["shapes"] / p["seconds"] if p["seconds"] else float("nan")
        lines.append(
            f"| {name}, {r['workers']} workers | {p['shapes']} | {p['seconds']:.1f} | {rate:.1f} | "
            f"{c['decomposed']} | {c['convex']} | {c['failed']} | {len(p['unusable_files'])} |"
        )
    return "\n".join([*lines, "", end])
