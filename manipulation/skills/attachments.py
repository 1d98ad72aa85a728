"""The paper's three attachment kinds as geometry and numbers: features, fit rules, strengths.

The handle's spec decides the kind: a screwdriver (``piercing_tool``) pierces, pliers and tongs
(``grasp_tool``) grasp, anything else joins by magnets. Strengths, each the load (N) above
which the join comes apart (see :mod:`manipulation.skills.tool`):

- magnetic: :data:`MAGNET_STRENGTH_N` = 40 N, the pull of a 10 mm neodymium disc pair in
  contact; magnets attach within :data:`MAGNET_RANGE_M` = 1 cm of each other.
- pierce: the friction of the pierced material on the driven-in tip, :data:`PIERCE_STRENGTH_N`
  (foam 15 N, paper 20 N); only pierceable materials let the tip in, by
  :data:`PIERCE_DEPTH_M` = 12 mm (at most 60 % of the part's thickness there).
- grasp: friction-limited, ``2 * mu * F_clamp``: two jaw faces each pressing with the tool's
  clamp force (:data:`CLAMP_FORCE_N`: pliers 100 N, a hand squeezing their levers; kitchen
  tongs 60 N) and ``mu`` the product of the two materials' friction coefficients (PyBullet's
  rule): tongs on a steel plate hold 16.8 N, pliers on a coin 32 N.

Every load on a join passes through the hand, whose grip gives way above 10 N
(:attr:`SkillConfig.hand_force_n`), so in use a join sees at most about that much plus the
handle's weight: only joins weaker than the grip come apart while the arm works with them.
  The part fits when its thickness across the jaws is at most the jaw width and the jaws
  cover at least :data:`MIN_JAW_COVER` of their depth of it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from toolsmith.manipulation.skills.geometry import Vector
from toolsmith.worlds.object_spec import ObjectSpec
from toolsmith.worlds.parts import Box, Cylinder, Part, local_aabb

MAGNET_RANGE_M = 0.01
MAGNET_STRENGTH_N = 40.0
PIERCE_STRENGTH_N = {"foam": 15.0, "paper": 20.0}
PIERCE_DEPTH_M = 0.012
PIERCE_SHARE = 0.6
CLAMP_FORCE_N = {"pliers": 100.0, "tongs": 60.0}
DEFAULT_CLAMP_FORCE_N = 20.0
MIN_JAW_COVER = 0.4

KINDS = ("pierce", "grasp", "magnetic")


def join_kind(handle: ObjectSpec) -> str:
    """Return the attachment kind the handle makes: pierce, grasp or magnetic."""
    if handle.piercing_tool:
        return "pierce"
    if handle.grasp_tool is not None:
        return "grasp"
    return "magnetic"


def surface_normal(parts: Sequence[Part], point: Vector) -> NDArray[np.float64]:
    """Return the outward unit normal (3,) of the part surface nearest ``point`` (object frame)."""
    best, normal = np.inf, np.array([0.0, 0.0, 1.0])
    for part in parts:
        rotation = part.rotation()
        local = rotation.T @ (np.asarray(point, dtype=np.float64) - np.asarray(part.position))
        distance, local_normal = _nearest_face(part, local)
        if distance < best:
            best, normal = distance, rotation @ local_normal
    return np.asarray(normal / np.linalg.norm(normal), dtype=np.float64)


def _nearest_face(part: Part, q: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
    """|distance| from ``q`` (part frame) to the part's surface, and that face's normal."""
    if isinstance(part, Box):
        gaps = np.abs(q) - np.asarray(part.half_extents)
        axis = int(np.argmax(gaps))
        normal = np.zeros(3)
        normal[axis] = 1.0 if q[axis] >= 0.0 else -1.0
        return abs(float(gaps[axis])), normal
    radial = np.array([q[0], q[1], 0.0])
    r = float(np.linalg.norm(radial))
    if isinstance(part, Cylinder):
        side, cap = r - part.radius, abs(float(q[2])) - part.length / 2.0
        if cap >= side or r < 1e-9:
            return abs(cap), np.array([0.0, 0.0, 1.0 if q[2] >= 0.0 else -1.0])
        return abs(side), radial / r
    full = float(np.linalg.norm(q))
    return abs(full - part.radius), (q / full if full > 1e-9 else np.array([0.0, 0.0, 1.0]))


@dataclass(frozen=True)
class Tip:
    """A screwdriver's tip in its frame: the very end point and the shaft direction toward it."""

    point: NDArray[np.float64]
    axis: NDArray[np.float64]


def tip_of(handle: ObjectSpec) -> Tip | None:
    """Return the handle's piercing tip (the ``tip``-role parts), or None."""
    tips = handle.parts_with_role("tip")
    if not tips:
        return None
    grip_parts = handle.parts_with_role("handle") or handle.parts
    low, high = local_aabb(grip_parts)
    tip_low, tip_high = local_aabb(tips)
    tip_centre = (tip_low + tip_high) / 2.0
    axis = tip_centre - (low + high) / 2.0
    axis /= np.linalg.norm(axis)
    reach = float(np.abs(axis) @ ((tip_high - tip_low) / 2.0))
    return Tip(tip_centre + axis * reach, axis)


@dataclass(frozen=True)
class Jaws:
    """Pliers' or tongs' jaws in the tool's frame.

    Attributes:
        centre: midpoint between the two jaws, m.
        closing: unit axis from one jaw to the other (the jaws close along it).
        depth: unit axis along the jaws, from their root toward their mouth.
        mouth: the jaws' open end on the centre line, m.
        width_m: the opening between the jaws (``grasp_tool.jaw_width_m``).
        depth_m: the jaws' length (``grasp_tool.jaw_depth_m``).
    """

    centre: NDArray[np.float64]
    closing: NDArray[np.float64]
    depth: NDArray[np.float64]
    mouth: NDArray[np.float64]
    width_m: float
    depth_m: float


def jaws_of(handle: ObjectSpec) -> Jaws | None:
    """Return the jaws of a grasping tool (two ``jaw``-role parts), or None."""
    jaws = handle.parts_with_role("jaw")
    if handle.grasp_tool is None or len(jaws) != 2:
        return None
    a, b = (np.asarray(jaw.position) for jaw in jaws)
    closing = (a - b) / np.linalg.norm(a - b)
    centre = (a + b) / 2.0
    low, high = local_aabb(handle.parts_with_role("handle") or handle.parts)
    depth = centre - (low + high) / 2.0
    depth -= (depth @ closing) * closing
    depth /= np.linalg.norm(depth)
    _, jaw_high = local_aabb(jaws)
    reach = float(jaw_high @ depth - centre @ depth)
    tool = handle.grasp_tool
    return Jaws(centre, closing, depth, centre + depth * reach, tool.jaw_width_m, tool.jaw_depth_m)


@dataclass(frozen=True)
class JawGrip:
    """Where the jaws take the part, in the part's frame.

    Attributes:
        thin_axis: index of the part axis across the jaws (its thinnest).
        thickness_m: the part's extent along it.
        insertion_axis: index of the part axis the jaws slide along.
        length_m: the part's extent along the insertion axis.
        cover_m: how deep the jaws go over the part, ``min(jaw depth, length / 2)``.
    """

    thin_axis: int
    thickness_m: float
    insertion_axis: int
    length_m: float
    cover_m: float


def jaw_grips(part: ObjectSpec, jaws: Jaws) -> list[JawGrip]:
    """Return the grips the jaws can take of ``part``, preferred first.

    The jaws close across the part's thinnest axis and slide along one of its other axes, along
    which they must cover at least MIN_JAW_COVER of their depth; the shorter axis comes first
    (a rake head then lies across the tool, a stick is taken by its end). With no such grip,
    the best-covered one alone.
    """
    dims = part.dimensions_m
    thin = int(np.argmin(dims))
    others = sorted((k for k in range(3) if k != thin), key=lambda k: float(dims[k]))
    grips = [
        JawGrip(thin, float(dims[thin]), k, float(dims[k]), min(jaws.depth_m, float(dims[k]) / 2))
        for k in others
    ]
    covered = [g for g in grips if g.cover_m >= MIN_JAW_COVER * jaws.depth_m]
    return covered or [grips[-1]]


def clamp_strength(handle: ObjectSpec, part: ObjectSpec) -> float:
    """Return the friction-limited strength (N) of a grasp join: ``2 mu F_clamp``."""
    force = CLAMP_FORCE_N.get(handle.kind, DEFAULT_CLAMP_FORCE_N)
    return 2.0 * handle.friction * part.friction * force


def pierce_strength(part: ObjectSpec) -> float:
    """Return the strength (N) of a tip driven into ``part`` (pierceable materials only)."""
    return PIERCE_STRENGTH_N.get(part.material, min(PIERCE_STRENGTH_N.values()))
