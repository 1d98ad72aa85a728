"""PyBullet bodies of catalogue objects: one base link with compound collision and visual shapes.

The base's inertial frame is the object frame (the spec's origin is its centre of mass), so
``getBasePositionAndOrientation`` returns the object pose. The inertia is the parts' exact
tensor by the parallel-axis theorem, reduced to its diagonal in object axes (the products of
inertia of these nearly symmetric objects are small; PyBullet's own estimate would be the
bounding box's, far off for bowls and tools).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.materials import get_material
from toolsmith.worlds.meshes import read_obj_triangles
from toolsmith.worlds.object_spec import ObjectSpec
from toolsmith.worlds.parts import Box, Cylinder, Part, Sphere, inertia_tensor
from toolsmith.worlds.pose import Pose

_SHAPE_TYPES = {Box: p.GEOM_BOX, Cylinder: p.GEOM_CYLINDER, Sphere: p.GEOM_SPHERE}


def _shape_arrays(parts: Sequence[Part]) -> dict[str, list[object]]:
    """Return the per-part argument lists shared by PyBullet's collision and visual arrays."""
    arrays: dict[str, list[object]] = {
        "shapeTypes": [],
        "radii": [],
        "halfExtents": [],
        "lengths": [],
    }
    for part in parts:
        arrays["shapeTypes"].append(_SHAPE_TYPES[type(part)])
        arrays["halfExtents"].append(
            list(part.half_extents) if isinstance(part, Box) else [0.0] * 3
        )
        arrays["radii"].append(0.0 if isinstance(part, Box) else part.radius)
        arrays["lengths"].append(part.length if isinstance(part, Cylinder) else 0.0)
    return arrays


def _create_mesh_shapes(client_id: int, spec: ObjectSpec) -> tuple[int, int]:
    """Create a foreign object's collision and visual shapes from its meshes; return their ids."""
    assert spec.mesh is not None
    mesh = spec.mesh
    collision = p.createCollisionShape(
        p.GEOM_MESH,
        fileName=mesh.collision_file,
        meshScale=list(mesh.scale),
        collisionFramePosition=list(mesh.origin),
        collisionFrameOrientation=list(mesh.orientation),
        physicsClientId=client_id,
    )
    vertices, triangles = read_obj_triangles(Path(mesh.visual_file))
    visual = p.createVisualShape(
        p.GEOM_MESH,
        vertices=vertices.tolist(),
        indices=triangles.reshape(-1).tolist(),
        meshScale=list(mesh.scale),
        visualFramePosition=list(mesh.origin),
        visualFrameOrientation=list(mesh.orientation),
        physicsClientId=client_id,
    )
    if collision < 0 or visual < 0:
        raise ScenarioError(f"{spec.name}: PyBullet could not load its meshes")
    return collision, visual


def _create_shapes(client_id: int, spec: ObjectSpec) -> tuple[int, int]:
    """Create the compound collision and visual shapes of ``spec``; return their ids."""
    if spec.mesh is not None:
        return _create_mesh_shapes(client_id, spec)
    arrays = _shape_arrays(spec.parts)
    positions = [list(part.position) for part in spec.parts]
    orientations = [list(part.quaternion) for part in spec.parts]
    collision = p.createCollisionShapeArray(
        **arrays,
        collisionFramePositions=positions,
        collisionFrameOrientations=orientations,
        physicsClientId=client_id,
    )
    visual = p.createVisualShapeArray(
        **arrays,
        visualFramePositions=positions,
        visualFrameOrientations=orientations,
        physicsClientId=client_id,
    )
    if collision < 0 or visual < 0:
        raise ScenarioError(f"{spec.name}: PyBullet could not create its shapes")
    return collision, visual


def inertia_diagonal(spec: ObjectSpec) -> NDArray[np.float64]:
    """Return the (3,) inertia diagonal (kg m^2, object axes, about the centre of mass)."""
    return np.asarray(np.diag(inertia_tensor(spec.parts, spec.mass_kg)), dtype=np.float64)


def spawn_object(client_id: int, spec: ObjectSpec, pose: Pose) -> int:
    """Create ``spec`` as a dynamic PyBullet body at ``pose``.

    Args:
        client_id: PyBullet physics client.
        spec: The object.
        pose: World pose of the object frame (its centre of mass).

    Returns:
        The body's unique id.

    Raises:
        ScenarioError: If PyBullet rejects the shapes.
    """
    collision, visual = _create_shapes(client_id, spec)
    body = p.createMultiBody(
        baseMass=spec.mass_kg,
        baseCollisionShapeIndex=collision,
        baseVisualShapeIndex=visual,
        basePosition=list(pose.position),
        baseOrientation=list(pose.quaternion),
        # Bullet lets a multibody sleep only if it was created so; sleeping objects at rest
        # make a step of a ten-object table about four times cheaper. Any contact wakes them.
        flags=p.URDF_ENABLE_SLEEPING,
        physicsClientId=client_id,
    )
    if body < 0:
        raise ScenarioError(f"{spec.name}: PyBullet could not create the body")
    material = get_material(spec.material)
    p.changeDynamics(
        body,
        -1,
        lateralFriction=spec.friction,
        restitution=spec.restitution,
        rollingFriction=material.rolling_friction,
        spinningFriction=material.spinning_friction,
        localInertiaDiagonal=inertia_diagonal(spec).tolist(),
        physicsClientId=client_id,
    )
    p.changeVisualShape(body, -1, rgbaColor=list(spec.color_rgba), physicsClientId=client_id)
    return int(body)


def resting_pose(spec: ObjectSpec, x: float, y: float, surface_z: float, yaw: float = 0.0) -> Pose:
    """Return the pose that sets ``spec`` upright (as authored) on a surface at ``surface_z``.

    Args:
        spec: The object.
        x: World x of the centre of mass (m).
        y: World y of the centre of mass (m).
        surface_z: Height of the supporting surface (m).
        yaw: Rotation about the world z axis (rad); it does not change the height.

    Returns:
        The pose whose lowest point touches the surface.
    """
    low, _ = spec.aabb_local
    return Pose.from_xyz_yaw(x, y, surface_z - float(low[2]), yaw)


def object_aabb(client_id: int, body_id: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return the (3,) lower and upper corners (m, world frame) of a body's bounding box."""
    low, high = p.getAABB(body_id, -1, physicsClientId=client_id)
    return np.array(low, dtype=np.float64), np.array(high, dtype=np.float64)


def object_dimensions(client_id: int, body_id: int) -> NDArray[np.float64]:
    """Return the (3,) world-axis side lengths (m) of a body's bounding box."""
    low, high = object_aabb(client_id, body_id)
    return high - low
