"""PhysX collision shapes as meshes: one conversion for the planner, the recordings and the robot."""

from __future__ import annotations

import numpy as np
import sapien
import trimesh


def shape_mesh(shape) -> trimesh.Trimesh | None:
    """A trimesh of one PhysX collision shape in its body frame (None for planes and other kinds)."""
    physx = sapien.physx
    local = shape.local_pose.to_transformation_matrix()
    if isinstance(shape, physx.PhysxCollisionShapeConvexMesh | physx.PhysxCollisionShapeTriangleMesh):
        verts = np.asarray(shape.get_vertices(), float) * np.asarray(shape.get_scale(), float)
        mesh = trimesh.Trimesh(verts, np.asarray(shape.get_triangles()), process=False)
    elif isinstance(shape, physx.PhysxCollisionShapeBox):
        mesh = trimesh.creation.box(extents=2.0 * np.asarray(shape.half_size, float))
    else:
        return None
    return mesh.apply_transform(local)
