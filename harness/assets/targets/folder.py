"""A target written as a PartNet-Mobility-style folder: URDF, one OBJ per convex piece, semantics, meta."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import trimesh

from harness.assets.targets.catalog import GENERATOR_VERSION, target_name, target_split_of
from harness.assets.targets.parts import HANDLE_DENSITY, JOINT_DAMPING, WOOD_DENSITY, Piece, TargetSpec


def _fmt(x: float) -> str:
    s = f"{x:.6f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _vec(v) -> str:
    return " ".join(_fmt(float(x)) for x in v)


def _obj_text(mesh: trimesh.Trimesh) -> str:
    lines = [f"v {_fmt(v[0])} {_fmt(v[1])} {_fmt(v[2])}" for v in mesh.vertices]
    lines += [f"f {f[0] + 1} {f[1] + 1} {f[2] + 1}" for f in mesh.faces]
    return "\n".join(lines) + "\n"


def _inertial(pieces: list[Piece], origin: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass (link frame) and inertia tensor about it, from the convex pieces."""
    masses, coms, inertias = [], [], []
    for p in pieces:
        rho = HANDLE_DENSITY if p.handle else WOOD_DENSITY
        mp = p.mesh.mass_properties
        masses.append(rho * mp["volume"])
        coms.append(mp["center_mass"])
        inertias.append(rho * mp["inertia"])
    m = np.asarray(masses)
    total = float(m.sum())
    com = (m[:, None] * np.asarray(coms)).sum(axis=0) / total
    inertia = np.zeros((3, 3))
    for mi, ci, ii in zip(m, coms, inertias, strict=True):
        d = np.asarray(ci) - com
        inertia += ii + mi * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
    return total, com - origin, inertia


def _urdf_text(spec: TargetSpec, objs: dict[int, list[str]]) -> str:
    name = target_name(spec.category, spec.shape_id, spec.scale)
    out = ['<?xml version="1.0"?>', f'<robot name="{name}">', '  <link name="base"/>']
    for i, part in enumerate(spec.parts):
        link = f"link_{i}"
        org = part.anchor
        out.append(f'  <link name="{link}">')
        for fname in objs[i]:
            stem = Path(fname).stem
            tag = stem[len(link) + 1 :].replace("_", "-")  # e.g. handle-3, front-0
            geo = f'<origin xyz="{_vec(-org)}" rpy="0 0 0"/><geometry><mesh filename="{fname}"/></geometry>'
            out.append(f'    <visual name="{tag}">{geo}</visual>')
            out.append(f'    <collision name="{tag}">{geo}</collision>')
        mass, com, inertia = _inertial(part.pieces, org)
        out.append(
            f'    <inertial><origin xyz="{_vec(com)}" rpy="0 0 0"/><mass value="{mass:.6g}"/>'
            f'<inertia ixx="{inertia[0, 0]:.6g}" ixy="{inertia[0, 1]:.6g}" ixz="{inertia[0, 2]:.6g}" '
            f'iyy="{inertia[1, 1]:.6g}" iyz="{inertia[1, 2]:.6g}" izz="{inertia[2, 2]:.6g}"/></inertial>'
        )
        out.append("  </link>")
    for i, part in enumerate(spec.parts):
        parent = "base" if i == 0 else "link_0"
        jtype = part.joint_type
        out.append(f'  <joint name="joint_{i}" type="{jtype}">')
        out.append(f'    <origin xyz="{_vec(part.anchor)}" rpy="0 0 0"/>')
        out.append(f'    <parent link="{parent}"/>')
        out.append(f'    <child link="link_{i}"/>')
        if part.movable:
            out.append(f'    <axis xyz="{_vec(part.axis)}"/>')
            effort, vel = (100, 1.0) if jtype == "prismatic" else (100, 3.0)
            out.append(
                f'    <limit lower="{_fmt(part.lower)}" upper="{_fmt(part.upper)}" '
                f'effort="{effort}" velocity="{vel}"/>'
            )
            out.append(f'    <dynamics damping="{_fmt(JOINT_DAMPING)}" friction="{_fmt(part.friction)}"/>')
        out.append("  </joint>")
    out.append("</robot>")
    return "\n".join(out) + "\n"


def _meta(spec: TargetSpec, objs: dict[int, list[str]]) -> dict:
    bounds = spec.bounds()
    links = {}
    for i, part in enumerate(spec.parts):
        links[f"link_{i}"] = {
            "kind": part.kind,
            "joint": f"joint_{i}",
            "joint_type": part.joint_type,
            "semantic_joint": part.semantic_joint,
            "semantic": part.semantic,
            "range": [round(part.lower, 6), round(part.upper, 6)],
            "axis": [round(float(a), 6) for a in part.axis] if part.movable else None,
            "origin": [round(float(a), 6) for a in part.anchor],
            "hinge_side": part.hinge_side,
            "joint_damping": JOINT_DAMPING if part.movable else 0.0,
            "joint_friction": part.friction,
            "objs": objs[i],
            "handle_objs": [f for f, p in zip(objs[i], part.pieces, strict=True) if p.handle],
        }
    return {
        "format": "partnet-mobility",
        "generator": "envaware procedural targets",
        "generator_version": GENERATOR_VERSION,
        "category": spec.category,
        "shape_id": spec.shape_id,
        "scale": spec.scale,
        "split": target_split_of(spec.category, spec.shape_id),
        "layout": spec.layout,
        "dims": {k: round(v, 6) for k, v in spec.dims.items()},
        "bounds": [[round(float(x), 6) for x in row] for row in bounds],
        "links": links,
    }


def write_target(spec: TargetSpec, folder: Path) -> None:
    """Write ``spec`` into the (new, empty or absent) ``folder`` in PartNet-Mobility layout."""
    folder = Path(folder)
    (folder / "textured_objs").mkdir(parents=True, exist_ok=True)
    objs: dict[int, list[str]] = {}
    for i, part in enumerate(spec.parts):
        counters: dict[str, int] = {}
        objs[i] = []
        for piece in part.pieces:
            k = counters.get(piece.kind, 0)
            counters[piece.kind] = k + 1
            fname = f"textured_objs/link_{i}_{piece.kind}_{k}.obj"
            (folder / fname).write_text(_obj_text(piece.mesh))
            objs[i].append(fname)
    (folder / "mobility.urdf").write_text(_urdf_text(spec, objs))
    sem = [f"link_{i} {p.semantic_joint} {p.semantic}" for i, p in enumerate(spec.parts)]
    (folder / "semantics.txt").write_text("\n".join(sem) + "\n")
    (folder / "meta.json").write_text(json.dumps(_meta(spec, objs), indent=1, sort_keys=True) + "\n")


def _folder_version(folder: Path) -> int | None:
    try:
        return int(json.loads((folder / "meta.json").read_text())["generator_version"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
