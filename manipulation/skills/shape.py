"""The held action part's shape in the hand's ``M`` frame: sample points, extremes, axes.

Tool motions are designed on points of the action part: its lowest point for a strike, its
leading edge for a spatula, its widest horizontal axis for a rake or squeegee blade. The part's
primitives are sampled (box corners, cylinder rims, sphere poles and equator), measured in
``M`` from the bodies' poses, and then rotated with any candidate ``M`` orientation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from toolsmith.manipulation.skills.geometry import body_pose, up
from toolsmith.manipulation.skills.tool import HeldTool
from toolsmith.worlds.object_spec import ObjectSpec
from toolsmith.worlds.parts import Box, Cylinder, Part

RIM_SAMPLES = 16
"""Points per cylinder rim."""


def part_samples(spec: ObjectSpec) -> NDArray[np.float64]:
    """Return (N, 3) float64 points (m, object frame) on the corners and rims of the parts."""
    points = [_samples(part) for part in spec.parts]
    return np.vstack(points)


def _samples(part: Part) -> NDArray[np.float64]:
    rotation, centre = part.rotation(), np.asarray(part.position)
    if isinstance(part, Box):
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
        local = signs * np.asarray(part.half_extents)
    else:
        angles = np.linspace(0.0, 2.0 * math.pi, RIM_SAMPLES, endpoint=False)
        ring = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)
        if isinstance(part, Cylinder):
            caps = [ring * part.radius + up(s * part.length / 2) for s in (-1, 1)]
            local = np.vstack(caps)
        else:
            local = np.vstack([ring * part.radius, [[0, 0, part.radius], [0, 0, -part.radius]]])
    return np.asarray(local @ rotation.T + centre, dtype=np.float64)


@dataclass(frozen=True)
class PartShape:
    """The action part as seen from the hand: sample points and axes in the ``M`` frame.

    Attributes:
        points: (N, 3) float64 sample points of the part in ``M``, m.
        centre: (3,) the part's bounding-box centre in ``M``, m.
        origin: (3,) the part's frame origin (its centre of mass) in ``M``, m.
        axes: (3, 3) the part's own axes as columns, in ``M``.
        dims: (3,) the part's extents along its axes, m.
    """

    points: NDArray[np.float64]
    centre: NDArray[np.float64]
    origin: NDArray[np.float64]
    axes: NDArray[np.float64]
    dims: NDArray[np.float64]

    def world(
        self, position: NDArray[np.float64], rotation: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """The sample points (N, 3) in the world with ``M`` at (``position``, ``rotation``)."""
        return np.asarray(self.points @ rotation.T + position, dtype=np.float64)

    def lowest(self, rotation: NDArray[np.float64], band_m: float = 0.001) -> NDArray[np.float64]:
        """The middle (3,) of the part's lowest points in ``M`` when ``M`` has ``rotation``."""
        heights = (self.points @ rotation.T)[:, 2]
        return np.asarray(self.points[heights <= heights.min() + band_m].mean(axis=0))

    def extreme(
        self, rotation: NDArray[np.float64], direction: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """The middle (3,) of the points farthest along the world ``direction``, in ``M``."""
        reach = (self.points @ rotation.T) @ direction
        return np.asarray(self.points[reach >= reach.max() - 0.001].mean(axis=0))

    def leading(
        self, rotation: NDArray[np.float64], direction: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Return the part's front along the horizontal world ``direction``, in ``M``.

        The point lies level with the part's centre across ``direction`` (so the front is
        centred on the part), as far along it as the part reaches, and as low as the front 5 mm
        of the part goes.
        """
        world = self.points @ rotation.T
        centre = rotation @ self.centre
        reach = world @ direction
        front = world[reach >= reach.max() - 0.005]
        point = centre + direction * float(reach.max() - centre @ direction)
        point[2] = float(front[:, 2].min())
        return np.asarray(rotation.T @ point)

    def thin_axis(self) -> NDArray[np.float64]:
        """The part's thinnest axis (3,) in ``M``."""
        return np.asarray(self.axes[:, int(np.argmin(self.dims))])

    def width_axis(self, rotation: NDArray[np.float64]) -> NDArray[np.float64]:
        """The horizontal world direction (3,) along which the part is widest, with ``rotation``."""
        flat = (self.points @ rotation.T)[:, :2]
        flat = flat - flat.mean(axis=0)
        _, vectors = np.linalg.eigh(flat.T @ flat)
        main = vectors[:, -1]
        return np.array([main[0], main[1], 0.0])

    def width(self, rotation: NDArray[np.float64], direction: NDArray[np.float64]) -> float:
        """The part's extent (m) along the world ``direction`` with ``rotation``."""
        reach = (self.points @ rotation.T) @ direction
        return float(reach.max() - reach.min())


def part_shape(held: HeldTool, spec: ObjectSpec) -> PartShape:
    """Measure the joined action part in the held tool's ``M`` frame.

    Raises:
        ValueError: when the tool has no action part.
    """
    if held.join is None:
        raise ValueError("the held tool has no action part")
    m_position, m_rotation = held.hand_frame()
    position, rotation = body_pose(held.client_id, held.join.part_id)
    to_m = m_rotation.T @ rotation
    offset = m_rotation.T @ (position - m_position)
    low, high = spec.aabb_local
    return PartShape(
        points=part_samples(spec) @ to_m.T + offset,
        centre=to_m @ ((low + high) / 2.0) + offset,
        origin=offset,
        axes=to_m,
        dims=high - low,
    )


def tool_points(held: HeldTool, handle: ObjectSpec, part: ObjectSpec | None) -> NDArray[np.float64]:
    """Sample points (N, 3) of the whole held tool (handle, and part when joined) in ``M``, m."""
    m_position, m_rotation = held.hand_frame()
    bodies = [(held.handle_id, handle)]
    if held.join is not None and part is not None:
        bodies.append((held.join.part_id, part))
    points = []
    for body, spec in bodies:
        position, rotation = body_pose(held.client_id, body)
        world = part_samples(spec) @ rotation.T + position
        points.append((world - m_position) @ m_rotation)
    return np.vstack(points)
