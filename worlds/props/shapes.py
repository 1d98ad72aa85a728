"""Geometry helpers for the props: compound bodies from boxes and cylinders, and frame maths."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.pose import Pose

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
Rgba = tuple[float, float, float, float]

IDENTITY: Quat = (0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Part:
    """One primitive of a compound shape, placed in the body frame.

    Attributes:
        geom: ``"box"``, ``"cylinder"`` (axis along local z) or ``"sphere"``.
        size: box half extents (x, y, z); cylinder (radius, length, 0); sphere (radius, 0, 0); m.
        position: the primitive's centre in the body frame, m.
        quaternion: the primitive's orientation in the body frame, (x, y, z, w).
    """

    geom: str
    size: Vec3
    position: Vec3 = (0.0, 0.0, 0.0)
    quaternion: Quat = IDENTITY

    def __post_init__(self) -> None:
        """Check the kind and that the used sizes are positive."""
        used = {"box": 3, "cylinder": 2, "sphere": 1}.get(self.geom)
        if used is None:
            raise ScenarioError(f"Part.geom: expected box, cylinder or sphere, got {self.geom!r}")
        if any(s <= 0 for s in self.size[:used]):
            raise ScenarioError(f"Part.size: expected positive {self.geom} sizes, got {self.size}")


def box(half_extents: Vec3, position: Vec3 = (0.0, 0.0, 0.0), quaternion: Quat = IDENTITY) -> Part:
    """Return a box part with the given half extents (m) at ``position`` in the body frame."""
    return Part("box", half_extents, position, quaternion)


def cylinder(radius: float, length: float, position: Vec3 = (0.0, 0.0, 0.0)) -> Part:
    """Return a z-axis cylinder part of ``radius`` and ``length`` (m) centred at ``position``."""
    return Part("cylinder", (radius, length, 0.0), position)


def _shape_arrays(parts: Sequence[Part]) -> dict[str, list[object]]:
    """Return the keyword lists shared by ``createCollisionShapeArray`` and its visual twin."""
    geoms = {"box": p.GEOM_BOX, "cylinder": p.GEOM_CYLINDER, "sphere": p.GEOM_SPHERE}
    return {
        "shapeTypes": [geoms[part.geom] for part in parts],
        "halfExtents": [list(part.size) for part in parts],
        "radii": [part.size[0] for part in parts],
        "lengths": [part.size[1] for part in parts],
    }


def collision_shape(client_id: int, parts: Sequence[Part]) -> int:
    """Create one compound collision shape from ``parts`` and return its id."""
    return int(
        p.createCollisionShapeArray(
            **_shape_arrays(parts),
            collisionFramePositions=[list(part.position) for part in parts],
            collisionFrameOrientations=[list(part.quaternion) for part in parts],
            physicsClientId=client_id,
        )
    )


def visual_shape(client_id: int, parts: Sequence[Part]) -> int:
    """Create one compound visual shape from ``parts`` and return its id."""
    return int(
        p.createVisualShapeArray(
            **_shape_arrays(parts),
            visualFramePositions=[list(part.position) for part in parts],
            visualFrameOrientations=[list(part.quaternion) for part in parts],
            physicsClientId=client_id,
        )
    )


def create_body(
    client_id: int,
    parts: Sequence[Part],
    pose: Pose,
    mass_kg: float,
    rgba: Rgba,
    friction: float = 0.5,
    can_sleep: bool = False,
) -> int:
    """Create a single-link body (static when ``mass_kg`` is 0) and return its id.

    Args:
        client_id: the PyBullet client.
        parts: the primitives, in the body frame.
        pose: the body frame in the world.
        mass_kg: the mass; 0 makes the body static.
        rgba: the colour of every part.
        friction: the lateral friction coefficient.
        can_sleep: let Bullet deactivate the body while it rests (woken by any contact); many
            small resting bodies then cost little per step.

    Returns:
        The body's unique id. Restitution is 0 (the props are not bouncy).
    """
    body_id = int(
        p.createMultiBody(
            baseMass=mass_kg,
            baseCollisionShapeIndex=collision_shape(client_id, parts),
            baseVisualShapeIndex=visual_shape(client_id, parts),
            basePosition=list(pose.position),
            baseOrientation=list(pose.quaternion),
            flags=p.URDF_ENABLE_SLEEPING if can_sleep else 0,
            physicsClientId=client_id,
        )
    )
    p.changeDynamics(
        body_id, -1, lateralFriction=friction, restitution=0.0, physicsClientId=client_id
    )
    p.changeVisualShape(body_id, -1, rgbaColor=list(rgba), physicsClientId=client_id)
    return body_id


def create_visual_body(client_id: int, parts: Sequence[Part], pose: Pose, rgba: Rgba) -> int:
    """Create a static body with visual geometry only (nothing collides with it)."""
    body_id = int(
        p.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=-1,
            baseVisualShapeIndex=visual_shape(client_id, parts),
            basePosition=list(pose.position),
            baseOrientation=list(pose.quaternion),
            physicsClientId=client_id,
        )
    )
    p.changeVisualShape(body_id, -1, rgbaColor=list(rgba), physicsClientId=client_id)
    return body_id


def rotation_matrix(quaternion: Sequence[float]) -> NDArray[np.float64]:
    """Return the (3, 3) float64 rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = (float(q) for q in quaternion)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def to_world(pose: Pose, local: Sequence[float]) -> Vec3:
    """Map a point (m) from the frame ``pose`` into the world frame."""
    point = rotation_matrix(pose.quaternion) @ np.asarray(local, dtype=float)
    point += np.asarray(pose.position)
    return (float(point[0]), float(point[1]), float(point[2]))


def to_local(pose: Pose, points_world: NDArray[np.float64]) -> NDArray[np.float64]:
    """Map world points (N, 3) in m into the frame ``pose``; returns (N, 3) float64 in m."""
    offsets = np.atleast_2d(points_world) - np.asarray(pose.position)
    return offsets @ rotation_matrix(pose.quaternion)


def compose(pose: Pose, local: Pose) -> Pose:
    """Return the world pose of ``local``, a pose given in the frame ``pose``."""
    position, quaternion = p.multiplyTransforms(
        pose.position, pose.quaternion, local.position, local.quaternion
    )
    return Pose(tuple(position), tuple(quaternion))


def body_positions(client_id: int, body_ids: Sequence[int]) -> NDArray[np.float64]:
    """Return the (N, 3) float64 world positions (m) of the bodies' base frames."""
    if not body_ids:
        return np.zeros((0, 3))
    return np.array(
        [p.getBasePositionAndOrientation(b, physicsClientId=client_id)[0] for b in body_ids]
    )


def body_pose(client_id: int, body_id: int) -> Pose:
    """Return the current world pose of a body's base frame."""
    position, quaternion = p.getBasePositionAndOrientation(body_id, physicsClientId=client_id)
    return Pose(tuple(position), tuple(quaternion))


@dataclass(frozen=True)
class JointedLink:
    """A single moving link on a fixed base (the nail and the screw).

    Attributes:
        parts: the link's primitives, in the link (joint) frame.
        offset: the joint frame's position in the base frame, m.
        mass_kg: the link's mass.
        joint_type: ``pybullet.JOINT_PRISMATIC`` or ``pybullet.JOINT_REVOLUTE``.
        axis: the joint axis in the link frame (unit vector).
        rgba: the link's colour.
    """

    parts: Sequence[Part]
    offset: Vec3
    mass_kg: float
    joint_type: int
    axis: Vec3
    rgba: Rgba


def create_jointed_body(
    client_id: int, base_parts: Sequence[Part], pose: Pose, base_rgba: Rgba, link: JointedLink
) -> int:
    """Create a multibody with a fixed (massless) base and one jointed link; return its id.

    The base and its link do not collide with each other (no self-collision), so a nail
    can slide into its block.
    """
    body_id = int(
        p.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=collision_shape(client_id, base_parts),
            baseVisualShapeIndex=visual_shape(client_id, base_parts),
            basePosition=list(pose.position),
            baseOrientation=list(pose.quaternion),
            linkMasses=[link.mass_kg],
            linkCollisionShapeIndices=[collision_shape(client_id, link.parts)],
            linkVisualShapeIndices=[visual_shape(client_id, link.parts)],
            linkPositions=[list(link.offset)],
            linkOrientations=[list(IDENTITY)],
            linkInertialFramePositions=[[0.0, 0.0, 0.0]],
            linkInertialFrameOrientations=[list(IDENTITY)],
            linkParentIndices=[0],
            linkJointTypes=[link.joint_type],
            linkJointAxis=[list(link.axis)],
            physicsClientId=client_id,
        )
    )
    for link_index, rgba in ((-1, base_rgba), (0, link.rgba)):
        p.changeVisualShape(body_id, link_index, rgbaColor=list(rgba), physicsClientId=client_id)
        p.changeDynamics(body_id, link_index, restitution=0.0, physicsClientId=client_id)
    return body_id


def resist_joint(client_id: int, body_id: int, max_force: float) -> None:
    """Hold the body's joint 0 with a velocity motor (target 0) capped at ``max_force``.

    Such a motor acts like dry friction: it cancels any motion it can with at most
    ``max_force`` (N, or N·m for a revolute joint), so only a larger load moves the joint.
    """
    p.setJointMotorControl2(
        body_id,
        0,
        p.VELOCITY_CONTROL,
        targetVelocity=0.0,
        force=max_force,
        physicsClientId=client_id,
    )
