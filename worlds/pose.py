"""Rigid poses: position in metres and orientation as a unit quaternion (x, y, z, w)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from toolsmith.worlds.errors import ScenarioError


@dataclass(frozen=True)
class Pose:
    """A pose in the world frame.

    Attributes:
        position: (x, y, z) in metres, world frame.
        quaternion: (x, y, z, w), unit norm (normalised on construction).
    """

    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quaternion: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)

    def __post_init__(self) -> None:
        """Check lengths and finiteness, and normalise the quaternion."""
        if len(self.position) != 3 or len(self.quaternion) != 4:
            raise ScenarioError("pose: expected 3 position and 4 quaternion values")
        values = (*self.position, *self.quaternion)
        if not all(math.isfinite(float(v)) for v in values):
            raise ScenarioError(f"pose: non-finite value in {values}")
        norm = math.sqrt(sum(float(q) ** 2 for q in self.quaternion))
        if norm < 1e-9:
            raise ScenarioError("pose: zero quaternion")
        object.__setattr__(self, "position", tuple(float(p) for p in self.position))
        object.__setattr__(self, "quaternion", tuple(float(q) / norm for q in self.quaternion))

    @classmethod
    def from_xyz_yaw(cls, x: float, y: float, z: float, yaw: float = 0.0) -> Pose:
        """Return a pose at (x, y, z) rotated by ``yaw`` radians about the world z axis."""
        return cls((x, y, z), (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)))
