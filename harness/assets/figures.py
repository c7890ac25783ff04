"""Figures of the asset library: galleries of the procedural occluders.

Run ``python -m harness.assets.figures`` to write ``results/figures/occluders.png`` (one shape per
category) and ``results/figures/occluders_variety.png`` (four random shapes per category).
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from harness.assets.occluders import CATEGORIES, occluder_shape, split_of  # noqa: E402
from harness.assets.types import OccluderShape  # noqa: E402

_LIGHT = np.array([0.4, -0.7, 1.0])
_LIGHT /= np.linalg.norm(_LIGHT)


def draw_shape(
    ax,
    shape: OccluderShape,
    color: tuple[float, float, float] = (0.55, 0.7, 0.9),
    elev: float = 22.0,
    azim: float = -60.0,
) -> None:
    """Draw one shape's triangles on a 3-D axis, shaded by face normal, with equal aspect.

    Faces turned away from the camera are dropped: every part is closed, so they are hidden anyway,
    and matplotlib's painter's sort would otherwise draw some of them over the front.
    """
    mesh = shape.mesh()
    e, a = np.radians(elev), np.radians(azim)
    eye = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    front = mesh.face_normals @ eye > 0.0
    tris = mesh.triangles[front]
    shade = 0.3 + 0.7 * np.clip(mesh.face_normals[front] @ _LIGHT, 0.0, 1.0)
    colors = np.clip(np.outer(shade, color), 0.0, 1.0)
    # Edges in the face colour hide the hairline seams antialiasing leaves between triangles.
    ax.add_collection3d(Poly3DCollection(tris, facecolors=colors, edgecolors=colors, linewidths=0.3))
    lo, hi = mesh.bounds
    centre = 0.5 * (lo + hi)
    half = 0.5 * float(np.max(hi - lo))
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()


def render_occluder_gallery(
    path: str | os.PathLike[str], shape_ids: dict[str, list[int]] | None = None
) -> Path:
    """Save a PNG gallery of the 12 occluder categories (3 x 4 grid; one panel per category).

    ``shape_ids`` picks the shapes per category (default: shape 0 of each). With several ids per
    category, a category's shapes sit side by side, fewer categories to a row (a variety gallery).
    Novel categories are drawn in orange, train categories in blue. Returns the path written.
    """
    ids = shape_ids if shape_ids is not None else {name: [0] for name in CATEGORIES}
    per = max(len(v) for v in ids.values())
    # One category per panel in a 3 x 4 grid; with several shapes each, two categories a row.
    cols = 4 if per == 1 else max(1, 8 // per)
    rows = -(-len(ids) // cols)
    fig = plt.figure(figsize=(cols * 2.6 * per, rows * 2.8))
    outer = fig.add_gridspec(rows, cols, wspace=0.05, hspace=0.12)
    for k, (name, chosen) in enumerate(ids.items()):
        inner = outer[k // cols, k % cols].subgridspec(1, per, wspace=0.0)
        for j, shape_id in enumerate(chosen):
            ax = fig.add_subplot(inner[0, j], projection="3d")
            shape = occluder_shape(name, shape_id)
            novel = CATEGORIES[name].novel
            draw_shape(ax, shape, (0.95, 0.65, 0.45) if novel else (0.55, 0.7, 0.9))
            title = name if per == 1 else f"{name} #{shape_id}"
            ax.set_title(f"{title}\n{split_of(name, shape_id)}, {len(shape.parts)} parts", fontsize=9)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=80, bbox_inches="tight")
    plt.close(fig)
    return out


def render_variety_gallery(path: str | os.PathLike[str], per_category: int = 4, seed: int = 0) -> Path:
    """Save a gallery of ``per_category`` random shapes of every category."""
    rng = np.random.default_rng(seed)
    ids = {
        name: sorted(
            int(i) for i in rng.choice(info.total, size=min(per_category, info.total), replace=False)
        )
        for name, info in CATEGORIES.items()
    }
    return render_occluder_gallery(path, ids)


if __name__ == "__main__":
    figures = Path("results/figures")
    print(render_occluder_gallery(figures / "occluders.png"))
    print(render_variety_gallery(figures / "occluders_variety.png"))
