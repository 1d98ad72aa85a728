"""Where the robot believes an object lies: the pose and points perception gave it.

The skills aim their first contact with an object (the grasp of a handle, the tip's or the
magnet's or the jaws' target on an action part, the spot a part is picked from) at an
:class:`ObjectEstimate` when the context holds one (``SkillContext.estimates``, set by the
executive from the camera's latest frame). Without one, a context that may aim at the truth
(``SkillContext.aim_at_truth``: suite verification, ``toolsmith try`` and skill tests, which
measure what a construction can do when the robot knows where everything is) aims at the
simulator's body; the executive's does not, and the skill fails with "X is not perceived".
Once the hand holds a tool, the skills read the tool's pose in the hand from the simulator: a
real robot knows its grasp from its own hand.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from toolsmith.manipulation.errors import ManipulationError

SURFACE_RADIUS_M = 0.006
"""Seen points this close (horizontally) to a point are its surface from above (m)."""


@dataclass(frozen=True)
class ObjectEstimate:
    """An object's pose and seen points, as perceived.

    Attributes:
        position_m: (3,) float64 the object frame's origin (its model's), world frame, m.
        rotation: (3, 3) float64 the object frame's axes as columns, world frame.
        points_world: (N, 3) float64 the points the camera saw on the object, world frame, m
            (N >= 1).
        rms_m: How far the seen points lie from the model at this pose (root mean square, m).
    """

    position_m: NDArray[np.float64]
    rotation: NDArray[np.float64]
    points_world: NDArray[np.float64]
    rms_m: float = 0.0

    def __post_init__(self) -> None:
        """Check the shapes and store read-only copies.

        Raises:
            ManipulationError: A field of the wrong shape, not finite, or not a rotation.
        """
        position = _array(self.position_m, (3,), "position_m")
        rotation = _array(self.rotation, (3, 3), "rotation")
        if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-6):
            raise ManipulationError("ObjectEstimate: rotation: expected an orthonormal matrix")
        points = np.array(self.points_world, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
            raise ManipulationError(
                f"ObjectEstimate: points_world: expected (N, 3) with N >= 1, got {points.shape}"
            )
        if not np.isfinite(points).all():
            raise ManipulationError("ObjectEstimate: points_world: expected finite values")
        points.setflags(write=False)
        object.__setattr__(self, "position_m", position)
        object.__setattr__(self, "rotation", rotation)
        object.__setattr__(self, "points_world", points)

    @property
    def frame(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The (position (3,), rotation (3, 3)) of the object frame, world, m."""
        return self.position_m, self.rotation

    @property
    def top_z_m(self) -> float:
        """The highest seen point's height, world frame, m."""
        return float(self.points_world[:, 2].max())

    def surface_above(self, point: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """The seen surface straight above (or below) ``point``: (3,) world, m, or None.

        The highest seen point within :data:`SURFACE_RADIUS_M` horizontally, at ``point``'s x
        and y; None when the camera saw nothing there.
        """
        near = np.linalg.norm(self.points_world[:, :2] - point[:2], axis=1) <= SURFACE_RADIUS_M
        if not near.any():
            return None
        return np.array([point[0], point[1], float(self.points_world[near, 2].max())])


def _array(values: object, shape: tuple[int, ...], name: str) -> NDArray[np.float64]:
    """A read-only float64 copy of ``values`` of ``shape``, finite."""
    array = np.array(values, dtype=np.float64)
    if array.shape != shape or not np.isfinite(array).all():
        raise ManipulationError(
            f"ObjectEstimate: {name}: expected finite values of shape {shape}, got {array.shape}"
        )
    array.setflags(write=False)
    return array
