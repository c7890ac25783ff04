"""``harness bench --only outside``: an outside occluder folder under the size rule.

:func:`write_outside_folder` writes the benchmark's own novel shapes as a user's folder comes (URDF
files, an ``occluders.yaml`` per category); :func:`bench_outside` measures push influence on the
same scenes of novel.yaml with that folder's occluders and with the procedural ones.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from harness import seeding
from harness.bench import markers, section_head

OUTSIDE_SCENES, OUTSIDE_POINTS, OUTSIDE_SHAPES = 12, 10, 60
"""``bench --only outside``: scenes and labelled push points of novel.yaml, and shapes in the folder."""
STAND_HEIGHTS_M = (0.1, 0.3)
"""Declared real heights of the written folder's tabletop categories (a kitchen's jars and kettles)."""


def write_outside_folder(out: Path, shapes: int = OUTSIDE_SHAPES, seed: int = 0) -> Path:
    """An outside occluder folder the way a user's comes, and a scenario of novel.yaml that uses it.

    The shapes are the benchmark's own novel-split shapes, drawn uniformly over every novel shape
    (as ``pick: shape`` draws them), written as URDF files 10-25 cm tall (a collision mesh per
    convex part), one folder per category
    with an ``occluders.yaml`` that declares what a user would know of such objects: the floor
    categories' real heights, and that jars and kettles stand on something. So the folder poses
    the problem of its procedural twin exactly when the size rule applies to outside shapes.
    """

    from harness.assets.occluders import NOVEL_CATEGORIES, occluder_shape, shape_ids
    from harness.scenario import DEFAULT_HEIGHTS_M, DEFAULT_STANDS

    out = Path(out)
    everything = [(c, i) for c in NOVEL_CATEGORIES for i in shape_ids(c, "novel")]
    rng = seeding.rng(seed, "outside_folder")
    picked = sorted(rng.choice(len(everything), size=min(shapes, len(everything)), replace=False).tolist())
    for k in picked:
        category, shape_id = everything[k]
        shape = occluder_shape(category, shape_id)
        unit = float(shape.bounds()[1][2] - shape.bounds()[0][2])
        factor = float(rng.uniform(0.10, 0.25)) / unit
        # A URDF with one collision mesh per convex part (as V-HACD output comes): the pieces are
        # used as given, as the procedural shape's are, and none goes through CoACD.
        name = f"{category}_{shape_id:04d}"
        parts = out / category / name
        parts.mkdir(parents=True, exist_ok=True)
        elements = []
        for j, part in enumerate(shape.parts):
            mesh = part.copy()
            mesh.apply_scale(factor)
            mesh.export(parts / f"part_{j:02d}.obj")
            elements.append(
                f'    <collision><geometry><mesh filename="{name}/part_{j:02d}.obj"/></geometry></collision>'
            )
        (out / category / f"{name}.urdf").write_text(
            f'<?xml version="1.0"?>\n<robot name="{name}">\n  <link name="base">\n'
            + "\n".join(elements)
            + "\n  </link>\n</robot>\n"
        )
    for category in sorted({everything[k][0] for k in picked}):
        lo, hi = STAND_HEIGHTS_M if category in DEFAULT_STANDS else DEFAULT_HEIGHTS_M[category]
        stands = "stands: true\n" if category in DEFAULT_STANDS else ""
        (out / category / "occluders.yaml").write_text(f"height_m: [{lo}, {hi}]\n{stands}")
    scenario = out / "novel_outside.yaml"
    scenario.write_text(
        f"include: {Path('scenarios/novel.yaml').resolve()}\nname: novel_outside\n"
        "occluders:\n  source:\n    directory: .\n"
    )
    return scenario


def bench_outside(folder: str | None, *, workers: int = 2) -> dict[str, Any]:
    """Push influence of novel.yaml's first scenes with an outside folder's occluders and with its own.

    ``folder``: a folder holding ``novel_outside.yaml`` (as :func:`write_outside_folder` writes it);
    written under runs/ when None. Both runs cache per scene under runs/bench-outside/, so an
    interrupted call resumes.
    """
    from harness.evaluation.influence import influence

    root = Path(folder) if folder else Path("runs") / "bench-outside" / "folder"
    scenario = root / "novel_outside.yaml"
    if not scenario.is_file():
        scenario = write_outside_folder(root)
    shapes = {c.name: len(list(c.glob("*.urdf"))) for c in sorted(root.iterdir()) if c.is_dir()}
    out = {"folder": str(root), "shapes": shapes}
    for name, path in (("outside", scenario), ("procedural", Path("scenarios/novel.yaml"))):
        out[name] = influence(
            path,
            task="push",
            scenes=OUTSIDE_SCENES,
            points=OUTSIDE_POINTS,
            workers=workers,
            out=Path("runs") / "bench-outside" / name,
            progress=False,
        )
    return out


def outside_markdown(r: dict[str, Any], command: str) -> str:
    """The BENCHMARKS.md section of :func:`bench_outside`."""
    end = markers("outside")[1]
    lines = [
        *section_head(
            "outside",
            "Outside occluders under the size rule (push influence, the same scenes with either occluders)",
            command,
        ),
        f"The outside folder: {sum(r['shapes'].values())} shapes "
        f"({', '.join(f'{k} {v}' for k, v in r['shapes'].items())}), the benchmark's novel shapes drawn "
        "uniformly and written as URDF files 10-25 cm tall (one collision mesh per convex part, used as "
        "given), each category folder with an occluders.yaml "
        "of its real heights (jars and kettles: tabletop objects on a stand); `harness.bench."
        "outside.write_outside_folder`. Scenes and points: the first "
        f"{OUTSIDE_SCENES} scenes of scenarios/novel.yaml, {OUTSIDE_POINTS} labelled push points each.",
        "",
        "| occluders | scenes | attempts | influence | success->failure | free-space success | harness "
        "failures | occluder tops (m, min / mean / max) | hidden share of the movable surface | seconds |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in ("outside", "procedural"):
        s = r[name]
        for source, v in (s.get("by_source") or {}).items():
            top = v["top_m"] or {}
            lines.append(
                f"| {name} ({source}) | {s['scenes']} | {s['attempts']} | {s['influence']} | "
                f"{s['success_to_failure']} | {s['free_success']} | {s['harness_failures']} | "
                f"{top.get('min')} / {top.get('mean')} / {top.get('max')} | {v['hidden_share']} | "
                f"{s['seconds']} |"
            )
    gap = None
    if r["outside"]["influence"] is not None and r["procedural"]["influence"] is not None:
        gap = round(abs(r["outside"]["influence"] - r["procedural"]["influence"]), 4)
    lines += ["", f"Influence difference (outside - procedural, absolute): {gap}.", "", end]
    return "\n".join(lines)
