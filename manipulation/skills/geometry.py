"""Rotation and frame arithmetic for the skills: matrices, quaternions, minimal rotations, yaw.

Quaternions are (x, y, z, w) tuples as PyBullet uses them; rotation matrices are (3, 3) float64
arrays whose columns are the rotated frame's axes in the parent frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from toolsmith.worlds.pose import Pose

Frame = tuple[NDArray[np.float64], NDArray[np.float64]]
"""A pose as (position (3,) m, rotation (3, 3)), world frame."""

Quat = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]
Vector = Sequence[float] | NDArray[np.float64]
"""A point or direction (3,): a sequence of floats or a float64 array."""

IDENTITY_QUAT: Quat = (0.0, 0.0, 0.0, 1.0)
DOWN: NDArray[np.float64] = np.array([0.0, 0.0, -1.0])
"""World -z: the direction the hand points in and the direction tools hang."""


def matrix(quaternion: Vector) -> NDArray[np.float64]:
    """Return the (3, 3) rotation matrix of a unit quaternion (x, y, z, w)."""
    return np.array(p.getMatrixFromQuaternion(list(quaternion)), dtype=np.float64).reshape(3, 3)


def quaternion(rotation: NDArray[np.float64]) -> Quat:
    """Return the unit quaternion (x, y, z, w) of a (3, 3) rotation matrix (Shepperd's method)."""
    m = np.asarray(rotation, dtype=np.float64)
    trace = float(np.trace(m))
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s
    norm = math.sqrt(sum(float(v) ** 2 for v in q))
    x, y, z, w = (float(v) / norm for v in q)
    return (x, y, z, w)


def axis_angle(axis: Vector, angle: float) -> NDArray[np.float64]:
    """Return the (3, 3) rotation by ``angle`` rad about the unit ``axis`` (Rodrigues)."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def rotation_between(
    a: Vector, b: Vector, fallback_axis: Vector | None = None
) -> NDArray[np.float64]:
    """Return the smallest rotation (3, 3) that turns direction ``a`` onto direction ``b``.

    Args:
        a: start direction (any length > 0).
        b: goal direction.
        fallback_axis: rotation axis used when ``a`` and ``b`` are opposite (default: any axis
            perpendicular to ``a``).
    """
    u = np.asarray(a, dtype=np.float64) / np.linalg.norm(a)
    v = np.asarray(b, dtype=np.float64) / np.linalg.norm(b)
    cross = np.cross(u, v)
    dot = float(np.clip(u @ v, -1.0, 1.0))
    if np.linalg.norm(cross) > 1e-9:
        return axis_angle(cross, math.acos(dot))
    if dot > 0.0:
        return np.eye(3)
    axis = np.asarray(fallback_axis, dtype=np.float64) if fallback_axis is not None else None
    if axis is None or np.linalg.norm(np.cross(axis, u)) < 1e-9:
        axis = np.cross(u, [1.0, 0.0, 0.0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(u, [0.0, 1.0, 0.0])
    axis = axis - (axis @ u) * u
    return axis_angle(axis, math.pi)


def rotation_angle(rotation: NDArray[np.float64]) -> float:
    """Return the angle (rad, 0 to pi) of a rotation matrix."""
    return math.acos(float(np.clip((np.trace(rotation) - 1.0) / 2.0, -1.0, 1.0)))


def top_down(yaw: float) -> NDArray[np.float64]:
    """Return the hand orientation (3, 3) pointing straight down, turned by ``yaw`` about z.

    It is ``R_z(yaw) R_x(pi)``: the hand's z axis is world -z and its x axis is
    (cos yaw, sin yaw, 0), as in :class:`manipulation.grasping.TopDownGrasp`.
    """
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])


def best_yaw(rotation: NDArray[np.float64]) -> float:
    """Return the yaw whose :func:`top_down` orientation is closest to ``rotation`` (3, 3).

    It maximises ``trace(top_down(yaw).T @ rotation)``, so the rotation left for the wrist,
    ``top_down(yaw).T @ rotation``, has the smallest angle.
    """
    m = rotation
    return math.atan2(m[0, 1] + m[1, 0], m[0, 0] - m[1, 1])


def nearest_angle(angle: float, reference: float) -> float:
    """Return ``angle`` plus a multiple of 2 pi, as close as possible to ``reference``."""
    return reference + math.remainder(angle - reference, 2.0 * math.pi)


def make_pose(position: Vector, rotation: NDArray[np.float64]) -> Pose:
    """Return the Pose at ``position`` (m) with orientation ``rotation`` (3, 3)."""
    x, y, z = (float(v) for v in position)
    return Pose((x, y, z), quaternion(rotation))


def body_pose(client_id: int, body_id: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return a body's base (position (3,) m, rotation (3, 3)) in the world."""
    position, orientation = p.getBasePositionAndOrientation(body_id, physicsClientId=client_id)
    return np.asarray(position, dtype=np.float64), matrix(orientation)


def to_world(
    frame: tuple[NDArray[np.float64], NDArray[np.float64]], local: Vector
) -> NDArray[np.float64]:
    """Map a point (m) from ``frame`` = (position, rotation) into the world; returns (3,)."""
    position, rotation = frame
    return np.asarray(position + rotation @ np.asarray(local, dtype=np.float64), dtype=np.float64)


def up(height: float) -> NDArray[np.float64]:
    """Return the world vector (3,) pointing ``height`` metres straight up."""
    return np.array([0.0, 0.0, float(height)])


def horizontal(vector: Vector) -> NDArray[np.float64]:
    """Return the unit horizontal part of ``vector`` (x, y, 0), or +x when it is vertical."""
    v = np.array([float(vector[0]), float(vector[1]), 0.0])
    norm = float(np.linalg.norm(v))
    return v / norm if norm > 1e-9 else np.array([1.0, 0.0, 0.0])
