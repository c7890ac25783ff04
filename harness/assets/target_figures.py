"""A gallery picture of procedural targets with their doors and drawers partly open (matplotlib, no renderer).

``python -m harness.assets.target_figures`` writes ``results/figures/targets.png``.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from harness.assets.loaders import TargetModel, load_target_folder
from harness.assets.targets import target_folder

GALLERY: tuple[tuple[str, int], ...] = (
    ("cabinet", 0),
    ("cabinet", 2),
    ("cabinet", 10),
    ("cabinet", 22),
    ("table", 1),
    ("table", 14),
)
"""The targets drawn by default: four cabinet layouts (kitchen, dresser, columns, flip-down door), two
tables."""

_COLOURS = {
    "body": (0.80, 0.68, 0.52),
    "door": (0.50, 0.66, 0.84),
    "flip_door": (0.72, 0.56, 0.82),
    "drawer": (0.56, 0.78, 0.56),
    "handle": (0.22, 0.22, 0.24),
}
_LIGHT = np.array([-0.55, -0.45, 0.70]) / np.linalg.norm([-0.55, -0.45, 0.70])


_ELEV, _AZIM = 22.0, -140.0  # the viewer on the -x (front) side, a little to the right (-y)


def _view_direction(elev: float, azim: float) -> np.ndarray:
    e, a = np.radians(elev), np.radians(azim)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def _triangles(
    model: TargetModel, fraction: float, view: np.ndarray, max_edge: float
) -> tuple[np.ndarray, np.ndarray]:
    """Front-facing world triangles (n, 3, 3) and shaded RGB colours (n, 3) at ``fraction`` of every range.

    Back faces are culled and big faces cut into small triangles, which is what keeps
    matplotlib's painter's algorithm (one depth per polygon) from drawing far faces over near ones.
    """
    import trimesh

    kinds = {name: info.get("kind", "door") for name, info in model.meta.get("links", {}).items()}
    tris, cols = [], []
    for link, mesh, handle in model.world_parts(model.qpos_at_fraction(fraction)):
        kind = "handle" if handle else kinds.get(link, "body" if not model.links[link].movable else "door")
        base = np.asarray(_COLOURS[kind])
        front = mesh.face_normals @ view > 1e-6
        if not front.any():
            continue
        verts, faces = trimesh.remesh.subdivide_to_size(mesh.vertices, mesh.faces[front], max_edge)
        tri = verts[faces]  # subdivision keeps no face map: normals come from the small triangles
        normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normals /= np.linalg.norm(normals, axis=1, keepdims=True) + 1e-12
        shade = 0.45 + 0.55 * np.clip(normals @ _LIGHT, 0.0, 1.0)
        tris.append(tri)
        cols.append(np.clip(base[None, :] * shade[:, None], 0, 1))
    return np.concatenate(tris), np.concatenate(cols)


def draw_target(
    ax, model: TargetModel, *, fraction: float = 0.6, title: str = "", max_edge: float = 0.05
) -> None:
    """Draw one target into a 3D axes: faces shaded by their normal, equal aspect, seen from the front."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    tris, cols = _triangles(model, fraction, _view_direction(_ELEV, _AZIM), max_edge)
    ax.add_collection3d(Poly3DCollection(tris, facecolors=cols, edgecolors=cols, linewidths=0.2))
    lo, hi = tris.reshape(-1, 3).min(axis=0), tris.reshape(-1, 3).max(axis=0)
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2 * 1.02
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(max(0.0, centre[2] - half), max(0.0, centre[2] - half) + 2 * half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_proj_type("ortho")  # back-face culling above assumes a parallel projection
    ax.view_init(elev=_ELEV, azim=_AZIM)
    ax.set_axis_off()
    if title:
        ax.set_title(title, fontsize=9)


def render_target_gallery(
    path: Path | str,
    items: Sequence[tuple[str, int]] = GALLERY,
    *,
    fraction: float = 0.6,
    cache_root: Path | None = None,
) -> Path:
    """Draw ``items`` (category, shape id), every joint at ``fraction`` of its range, into PNG ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    ncols = 3
    nrows = int(np.ceil(len(items) / ncols))
    fig = plt.figure(figsize=(4.2 * ncols, 4.0 * nrows), dpi=130)
    for k, (category, shape_id) in enumerate(items):
        model = load_target_folder(target_folder(category, shape_id, cache_root))
        ax = fig.add_subplot(nrows, ncols, k + 1, projection="3d")
        meta = model.meta
        n_mov = len(model.movable_links())
        split, layout = meta.get("split", "?"), meta.get("layout", "")
        title = f"{category} {shape_id:03d} ({split}): {layout}, {n_mov} movable"
        draw_target(ax, model, fraction=fraction, title=title)
    fig.suptitle(f"Procedural targets, joints at {fraction:.0%} of their range (front faces -x)", fontsize=11)
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.0, top=0.93, wspace=0.0, hspace=0.08)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


if __name__ == "__main__":
    out = render_target_gallery(sys.argv[1] if len(sys.argv) > 1 else "results/figures/targets.png")
    print(out)
