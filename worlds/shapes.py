"""Procedural builders that turn a few dimensions into compound parts (rings, vessels, combs).

Concave shapes (bowls, cups, rings, combs) are unions of boxes, which PyBullet collides exactly,
instead of one convex hull that would fill the hollow. Every builder returns parts in its own
frame; ``transformed`` places the result in the object frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from types import MappingProxyType

import numpy as np

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.parts import IDENTITY, Box, Cylinder, Part, Quaternion, rotation_matrix


def quaternion_about_axis(axis: Sequence[float], angle_rad: float) -> Quaternion:
    """Return the unit quaternion (x, y, z, w) of a rotation by ``angle_rad`` about ``axis``."""
    ax = np.asarray(axis, dtype=float)
    ax = ax / np.linalg.norm(ax)
    s = math.sin(angle_rad / 2.0)
    return (float(ax[0] * s), float(ax[1] * s), float(ax[2] * s), math.cos(angle_rad / 2.0))


def quaternion_multiply(a: Sequence[float], b: Sequence[float]) -> Quaternion:
    """Return the Hamilton product ``a * b`` (rotation ``b`` first, then ``a``), xyzw order."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def transformed(
    parts: Sequence[Part], position: Sequence[float], quaternion: Sequence[float] = IDENTITY
) -> tuple[Part, ...]:
    """Return ``parts`` rotated by ``quaternion`` and then moved by ``position`` (m)."""
    rot = rotation_matrix(quaternion)
    out: list[Part] = []
    for part in parts:
        x, y, z = rot @ np.array(part.position) + np.asarray(position, dtype=float)
        q = quaternion_multiply(quaternion, part.quaternion)
        out.append(replace(part, position=(float(x), float(y), float(z)), quaternion=q))
    return tuple(out)


def _require(condition: bool, field: str, expected: str, got: float) -> None:
    """Raise a ScenarioError naming ``field`` unless ``condition`` holds."""
    if not condition:
        raise ScenarioError(f"{field}: expected {expected}, got {got}")


def ring(
    outer_radius: float,
    inner_radius: float,
    height: float,
    segments: int = 12,
    flare_deg: float = 0.0,
) -> tuple[Part, ...]:
    """Return a ring (or, with ``flare_deg`` > 0, a flared band) of tangential boxes about z.

    Args:
        outer_radius: Outer radius at the bottom (m).
        inner_radius: Inner radius at the bottom (m); the wall is their difference.
        height: Vertical extent (m), centred on z = 0.
        segments: Number of boxes (4 gives a square frame).
        flare_deg: Outward tilt of each box from vertical (degrees), as in a bowl's wall.

    Returns:
        ``segments`` boxes with role ``"wall"``.
    """
    _require(
        0.0 < inner_radius < outer_radius, "inner_radius", f"in (0, {outer_radius})", inner_radius
    )
    _require(segments >= 3, "segments", "an integer >= 3", segments)
    _require(0.0 <= flare_deg < 60.0, "flare_deg", "an angle in [0, 60)", flare_deg)
    flare = math.radians(flare_deg)
    wall = outer_radius - inner_radius
    top_outer = outer_radius + height * math.tan(flare)
    half_length = top_outer * math.tan(math.pi / segments)
    centre = outer_radius - wall / 2.0 + height / 2.0 * math.tan(flare)
    half_extents = (half_length, wall / 2.0, height / (2.0 * math.cos(flare)))
    tilt = quaternion_about_axis((1.0, 0.0, 0.0), -flare)
    parts: list[Part] = []
    for i in range(segments):
        angle = 2.0 * math.pi * i / segments
        # Box y is radial, so a yaw of angle - 90 deg turns the box's +y to point outwards.
        yaw = quaternion_about_axis((0.0, 0.0, 1.0), angle - math.pi / 2.0)
        position = (centre * math.cos(angle), centre * math.sin(angle), 0.0)
        quaternion = quaternion_multiply(yaw, tilt)
        parts.append(
            Box(half_extents=half_extents, position=position, quaternion=quaternion, role="wall")
        )
    return tuple(parts)


def vessel(
    outer_radius: float,
    height: float,
    wall: float,
    base: float,
    segments: int = 12,
    flare_deg: float = 0.0,
) -> tuple[Part, ...]:
    """Return an open vessel (bowl, cup, pot): a base disc and a ring wall on top of it.

    Args:
        outer_radius: Outer radius at the bottom (m).
        height: Total height, base included (m); the base's underside is at z = 0.
        wall: Wall thickness (m).
        base: Base thickness (m).
        segments: Number of wall boxes.
        flare_deg: Outward tilt of the wall (degrees).

    Returns:
        The base (role ``"base"``) followed by the wall boxes.
    """
    _require(0.0 < base < height, "base", f"a thickness in (0, {height})", base)
    _require(0.0 < wall < outer_radius, "wall", f"a thickness in (0, {outer_radius})", wall)
    wall_height = height - base
    walls = ring(outer_radius, outer_radius - wall, wall_height, segments, flare_deg)
    disc = Cylinder(radius=outer_radius, length=base, position=(0.0, 0.0, base / 2.0), role="base")
    return (disc, *transformed(walls, (0.0, 0.0, base + wall_height / 2.0)))


def comb(
    length: float,
    spine_width: float,
    thickness: float,
    teeth: int,
    tooth_length: float,
    tooth_width: float,
    tooth_thinning: float = 0.8,
) -> tuple[Part, ...]:
    """Return a flat comb: a spine along x and ``teeth`` teeth pointing along -y.

    The teeth are thinner than the spine, as on real combs; lying flat, the comb then rests on
    its spine alone, which keeps PyBullet's contact count (and step time) low.

    Args:
        length: Spine length along x (m).
        spine_width: Spine width along y (m).
        thickness: Thickness along z of spine and teeth (m), centred on z = 0.
        teeth: Number of teeth, spread evenly over the spine.
        tooth_length: Tooth length beyond the spine (m).
        tooth_width: Tooth width along x (m).
        tooth_thinning: Tooth thickness as a fraction of the spine's, in (0, 1].

    Returns:
        The spine (role ``"spine"``) followed by the teeth (role ``"tooth"``).
    """
    _require(teeth >= 2, "teeth", "an integer >= 2", teeth)
    _require(
        0.0 < tooth_width * teeth <= length,
        "tooth_width",
        f"teeth * width <= {length}",
        tooth_width,
    )
    _require(0.0 < tooth_thinning <= 1.0, "tooth_thinning", "a fraction in (0, 1]", tooth_thinning)
    half_t = thickness / 2.0
    spine = Box(half_extents=(length / 2.0, spine_width / 2.0, half_t), role="spine")
    pitch = (length - tooth_width) / (teeth - 1)
    y = -(spine_width + tooth_length) / 2.0
    tooth_half = (tooth_width / 2.0, tooth_length / 2.0, half_t * tooth_thinning)
    parts: list[Part] = [spine]
    for i in range(teeth):
        x = -length / 2.0 + tooth_width / 2.0 + i * pitch
        parts.append(Box(half_extents=tooth_half, position=(x, y, 0.0), role="tooth"))
    return tuple(parts)


def triangle(base: float, height: float, thickness: float, strips: int = 6) -> tuple[Part, ...]:
    """Return a flat isosceles triangle in the xy plane as a staircase of strips.

    Args:
        base: Base length along x (m), at y = 0.
        height: Apex height along +y (m).
        thickness: Thickness along z (m), centred on z = 0.
        strips: Number of strips; each is as wide as the triangle at its mid-height.

    Returns:
        ``strips`` boxes with role ``"plate"``.
    """
    _require(strips >= 2, "strips", "an integer >= 2", strips)
    step = height / strips
    parts: list[Part] = []
    for k in range(strips):
        width = base * (1.0 - (k + 0.5) / strips)
        half = (width / 2.0, step / 2.0, thickness / 2.0)
        parts.append(Box(half_extents=half, position=(0.0, (k + 0.5) * step, 0.0), role="plate"))
    return tuple(parts)


@dataclass(frozen=True)
class Builder:
    """A procedural builder and the parameters it accepts.

    Attributes:
        function: The builder; called with keyword arguments.
        lengths: Required length parameters (m, positive).
        optional: Optional parameters with their defaults (counts are ints, angles in degrees).
    """

    function: Callable[..., tuple[Part, ...]]
    lengths: tuple[str, ...]
    optional: Mapping[str, float | int]


BUILDERS: Mapping[str, Builder] = MappingProxyType(
    {
        "ring": Builder(
            ring, ("outer_radius", "inner_radius", "height"), {"segments": 12, "flare_deg": 0.0}
        ),
        "vessel": Builder(
            vessel, ("outer_radius", "height", "wall", "base"), {"segments": 12, "flare_deg": 0.0}
        ),
        "comb": Builder(
            comb,
            ("length", "spine_width", "thickness", "tooth_length", "tooth_width"),
            {"teeth": 8, "tooth_thinning": 0.8},
        ),
        "triangle": Builder(triangle, ("base", "height", "thickness"), {"strips": 6}),
    }
)
"""Builders by the name used in catalogue files (``{"builder": "vessel", ...}``)."""
