"""Primitive parts of compound objects (box, cylinder, sphere) and their mass properties.

Each part is placed in the object frame by a position (m) and a unit quaternion (x, y, z, w).
Cylinders follow PyBullet: the axis is the part's local z axis and ``length`` is the full length.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from toolsmith.worlds.errors import ScenarioError

Vector3 = tuple[float, float, float]
Quaternion = tuple[float, float, float, float]
IDENTITY: Quaternion = (0.0, 0.0, 0.0, 1.0)


def _check_placement(position: Sequence[float], quaternion: Sequence[float]) -> Quaternion:
    """Validate a part's placement and return its normalised quaternion."""
    if len(position) != 3 or not all(math.isfinite(v) for v in position):
        raise ScenarioError(f"position: expected 3 finite numbers, got {list(position)}")
    if len(quaternion) != 4 or not all(math.isfinite(v) for v in quaternion):
        raise ScenarioError(f"quaternion: expected 4 finite numbers, got {list(quaternion)}")
    norm = math.sqrt(sum(v * v for v in quaternion))
    if norm < 1e-9:
        raise ScenarioError(f"quaternion: expected a non-zero quaternion, got {list(quaternion)}")
    x, y, z, w = (float(v) / norm for v in quaternion)
    return (x, y, z, w)


def _check_positive(field: str, value: float) -> None:
    """Raise unless ``value`` is a finite positive length."""
    if not (math.isfinite(value) and value > 0.0):
        raise ScenarioError(f"{field}: expected a positive number, got {value}")


@dataclass(frozen=True, kw_only=True)
class _Placed:
    """Fields shared by every part: placement in the object frame and a role hint."""

    position: Vector3 = (0.0, 0.0, 0.0)
    quaternion: Quaternion = IDENTITY
    role: str = ""

    def _place(self) -> None:
        """Validate and normalise the placement (called by subclasses' ``__post_init__``)."""
        object.__setattr__(self, "quaternion", _check_placement(self.position, self.quaternion))
        object.__setattr__(self, "position", tuple(float(v) for v in self.position))

    def rotation(self) -> NDArray[np.float64]:
        """Return the (3, 3) rotation matrix of the part frame in the object frame."""
        return rotation_matrix(self.quaternion)


@dataclass(frozen=True, kw_only=True)
class Box(_Placed):
    """A box; ``half_extents`` are half side lengths (m) along the part's local axes."""

    half_extents: Vector3

    def __post_init__(self) -> None:
        """Validate half extents and placement."""
        values = list(self.half_extents)
        if len(values) != 3 or not all(math.isfinite(v) and v > 0.0 for v in values):
            raise ScenarioError(f"half_extents: expected 3 positive numbers, got {values}")
        object.__setattr__(self, "half_extents", tuple(float(v) for v in self.half_extents))
        self._place()

    @property
    def volume_m3(self) -> float:
        """Volume in m^3."""
        hx, hy, hz = self.half_extents
        return 8.0 * hx * hy * hz

    def local_inertia(self, mass_kg: float) -> NDArray[np.float64]:
        """Return the (3,) principal moments (kg m^2) about the centre along the local axes."""
        x, y, z = (2.0 * h for h in self.half_extents)
        return mass_kg / 12.0 * np.array([y * y + z * z, x * x + z * z, x * x + y * y])

    def local_half_extents(self) -> NDArray[np.float64]:
        """Return the (3,) half extents of the part's own bounding box (m)."""
        return np.array(self.half_extents)


@dataclass(frozen=True, kw_only=True)
class Cylinder(_Placed):
    """A solid cylinder of ``radius`` (m) and full ``length`` (m) along the part's local z."""

    radius: float
    length: float

    def __post_init__(self) -> None:
        """Validate radius, length and placement."""
        _check_positive("radius", self.radius)
        _check_positive("length", self.length)
        self._place()

    @property
    def volume_m3(self) -> float:
        """Volume in m^3."""
        return math.pi * self.radius**2 * self.length

    def local_inertia(self, mass_kg: float) -> NDArray[np.float64]:
        """Return the (3,) principal moments (kg m^2) about the centre along the local axes."""
        r2, h2 = self.radius**2, self.length**2
        side = mass_kg * (3.0 * r2 + h2) / 12.0
        return np.array([side, side, mass_kg * r2 / 2.0])

    def local_half_extents(self) -> NDArray[np.float64]:
        """Return the (3,) half extents of the part's own bounding box (m)."""
        return np.array([self.radius, self.radius, self.length / 2.0])


@dataclass(frozen=True, kw_only=True)
class Sphere(_Placed):
    """A solid sphere of ``radius`` (m)."""

    radius: float

    def __post_init__(self) -> None:
        """Validate radius and placement."""
        _check_positive("radius", self.radius)
        self._place()

    @property
    def volume_m3(self) -> float:
        """Volume in m^3."""
        return 4.0 / 3.0 * math.pi * self.radius**3

    def local_inertia(self, mass_kg: float) -> NDArray[np.float64]:
        """Return the (3,) principal moments (kg m^2) about the centre."""
        return np.full(3, 0.4 * mass_kg * self.radius**2)

    def local_half_extents(self) -> NDArray[np.float64]:
        """Return the (3,) half extents of the part's own bounding box (m)."""
        return np.full(3, self.radius)


Part = Box | Cylinder | Sphere


def rotation_matrix(quaternion: Sequence[float]) -> NDArray[np.float64]:
    """Return the (3, 3) rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = quaternion
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def total_volume(parts: Sequence[Part]) -> float:
    """Return the summed volume (m^3) of ``parts`` (overlaps are counted twice)."""
    return float(sum(part.volume_m3 for part in parts))


def centre_of_mass(parts: Sequence[Part]) -> NDArray[np.float64]:
    """Return the (3,) centre of mass (m, object frame) of uniform-density ``parts``."""
    weights = np.array([part.volume_m3 for part in parts])
    positions = np.array([part.position for part in parts])
    return np.asarray(weights @ positions / weights.sum(), dtype=np.float64)


def inertia_tensor(parts: Sequence[Part], mass_kg: float) -> NDArray[np.float64]:
    """Return the (3, 3) inertia tensor (kg m^2) about the object-frame origin.

    Args:
        parts: The parts, assumed of one uniform density.
        mass_kg: Total mass, shared among the parts by volume.

    Returns:
        The tensor in object-frame axes, by the parallel-axis theorem.
    """
    volume = total_volume(parts)
    tensor = np.zeros((3, 3))
    for part in parts:
        mass = mass_kg * part.volume_m3 / volume
        rot = part.rotation()
        offset = np.array(part.position)
        tensor += rot @ np.diag(part.local_inertia(mass)) @ rot.T
        tensor += mass * (offset @ offset * np.eye(3) - np.outer(offset, offset))
    return tensor


def local_aabb(parts: Sequence[Part]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return the (3,) lower and upper corners (m, object frame) bounding all parts."""
    lows, highs = [], []
    for part in parts:
        rot = part.rotation()
        if isinstance(part, Cylinder):
            axis = rot[:, 2]
            reach = np.abs(axis) * part.length / 2.0
            reach += part.radius * np.sqrt(np.clip(1.0 - axis**2, 0.0, 1.0))
        else:
            reach = np.abs(rot) @ part.local_half_extents()
        lows.append(np.array(part.position) - reach)
        highs.append(np.array(part.position) + reach)
    return np.min(lows, axis=0), np.max(highs, axis=0)


def translated(parts: Sequence[Part], offset: Sequence[float]) -> tuple[Part, ...]:
    """Return ``parts`` moved by ``offset`` (m) in the object frame."""
    dx, dy, dz = offset
    return tuple(
        replace(
            part, position=(part.position[0] + dx, part.position[1] + dy, part.position[2] + dz)
        )
        for part in parts
    )
