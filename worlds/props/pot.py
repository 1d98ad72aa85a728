"""The ladle's prop: small spheres in a fixed pot, to be carried to an empty bowl nearby."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.pose import Pose
from toolsmith.worlds.props.base import Prop, PropParams, seeded_rng
from toolsmith.worlds.props.shapes import (
    Part,
    body_pose,
    body_positions,
    box,
    compose,
    create_body,
    to_local,
)

_STEEL = (0.55, 0.57, 0.60, 1.0)
_CERAMIC = (0.92, 0.92, 0.88, 1.0)
_BEAN = (0.75, 0.25, 0.15, 1.0)


def open_box_parts(inner_half: float, wall_height: float, wall: float) -> list[Part]:
    """A square container, open on top: a base slab and four walls, in its own frame.

    Args:
        inner_half: half the inner side length, m.
        wall_height: height of the walls above the base, m.
        wall: thickness of the base and the walls, m.

    Returns:
        The five boxes; the frame's origin is the centre of the bottom face.
    """
    outer = inner_half + wall
    z_wall = wall + wall_height / 2
    side = (wall / 2, outer, wall_height / 2)
    front = (inner_half, wall / 2, wall_height / 2)
    edge = inner_half + wall / 2
    return [
        box((outer, outer, wall / 2), (0.0, 0.0, wall / 2)),
        box(side, (edge, 0.0, z_wall)),
        box(side, (-edge, 0.0, z_wall)),
        box(front, (0.0, edge, z_wall)),
        box(front, (0.0, -edge, z_wall)),
    ]


@dataclass(frozen=True)
class PotParams(PropParams):
    """Parameters of the pot-and-bowl prop (defaults in brackets).

    Attributes:
        pot_inner_m: inner side of the square pot [0.16].
        pot_height_m: wall height of the pot [0.07].
        bowl_inner_m: inner side of the square bowl [0.14].
        bowl_height_m: wall height of the bowl [0.04].
        wall_m: thickness of the walls and bases [0.008].
        bowl_offset_x_m: bowl centre from the pot centre along the prop's x [0.3].
        bowl_offset_y_m: the same along the prop's y [0.0].
        sphere_count: K, the spheres in the pot [12].
        sphere_radius_m: radius of each sphere [0.01].
        sphere_mass_kg: mass of each sphere [0.005].
        sphere_friction: lateral friction of the spheres [0.4].
        min_spheres: N, the spheres that must end in the bowl [2].
    """

    ANY_SIGN = frozenset({"bowl_offset_x_m", "bowl_offset_y_m"})

    pot_inner_m: float = 0.16
    pot_height_m: float = 0.07
    bowl_inner_m: float = 0.14
    bowl_height_m: float = 0.04
    wall_m: float = 0.008
    bowl_offset_x_m: float = 0.3
    bowl_offset_y_m: float = 0.0
    sphere_count: int = 12
    sphere_radius_m: float = 0.01
    sphere_mass_kg: float = 0.005
    sphere_friction: float = 0.4
    min_spheres: int = 2

    def _check_relations(self) -> None:
        """N <= K, the spheres fit in one layer, and the bowl does not overlap the pot."""
        if self.min_spheres > self.sphere_count:
            raise ScenarioError(
                f"min_spheres: {self.min_spheres} is more than sphere_count {self.sphere_count}"
            )
        cells = int(self.pot_inner_m // (2.4 * self.sphere_radius_m)) ** 2
        if self.sphere_count > cells:
            raise ScenarioError(
                f"sphere_count: {self.sphere_count} spheres do not fit in one layer of the "
                f"pot ({cells} places)"
            )
        reach = (self.pot_inner_m + self.bowl_inner_m) / 2 + 2 * self.wall_m
        if max(abs(self.bowl_offset_x_m), abs(self.bowl_offset_y_m)) < reach:
            raise ScenarioError(
                f"bowl_offset_x_m: the bowl overlaps the pot (offset under {reach:g} m)"
            )


class PotProp(Prop):
    """A fixed pot holding K small spheres and a fixed empty bowl beside it.

    Both containers are static square boxes open on top. The spheres start in one layer on the
    pot's floor, in cells drawn without replacement from a grid (seeded), with a little jitter.

    Threshold: ``spheres_in_bowl >= min_spheres`` (N = 2 of K = 12). A sphere counts when its
    centre is inside the bowl's inner square and between the bowl floor and its rim. Why: a
    concave scoop of a few centimetres lifts several spheres at once and keeps them while it
    moves, while a flat piece loses them as it tilts or accelerates (in the tests one sweep of
    a 7 cm cup lands 5 to 7 spheres in the bowl, a 7.6 cm flat plate on the same path none),
    and one sphere flicked over is not enough. N sits in the gap the suites measured: in
    paper-sim's and adapt-sim's physics verification the designated ladles land 3 to 5
    spheres (27 of their 40 uses, fresh and settled, exactly 3) and every other scoop use
    none (75 uses). N was 3 at first, the working ladles' lower edge: a disturbance as small
    as a run's scans before the join changed a count by one (adapt-sim cook-01: 3 spheres in
    its verification, 2 in the run), which flipped a scene's ground truth. With N = 2 a
    working ladle and a failing piece are each at least one sphere away from the threshold
    (``tests/executive/test_shipped_suites.py`` checks that the shipped suites keep this gap).

    The prop frame is ``pose``: origin at the centre of the pot's bottom face, z up; the bowl
    sits at (``bowl_offset_x_m``, ``bowl_offset_y_m``) in that frame.
    """

    kind = "pot"
    params_type = PotParams

    params: PotParams

    def _build(self, rng: np.random.Generator | None) -> None:
        """Create the prop's bodies (see the class docstring)."""
        client_id, pose = self.client_id, self.pose
        prm = self.params
        pot_parts = open_box_parts(prm.pot_inner_m / 2, prm.pot_height_m, prm.wall_m)
        bowl_parts = open_box_parts(prm.bowl_inner_m / 2, prm.bowl_height_m, prm.wall_m)
        self.bowl_pose = compose(pose, Pose((prm.bowl_offset_x_m, prm.bowl_offset_y_m, 0.0)))
        self.pot_id = create_body(client_id, pot_parts, pose, 0.0, _STEEL)
        self.bowl_id = create_body(client_id, bowl_parts, self.bowl_pose, 0.0, _CERAMIC)
        self.sphere_ids = [self._sphere(xyz) for xyz in self._sphere_spots(seeded_rng(rng))]
        self.body_ids.extend((self.pot_id, self.bowl_id, *self.sphere_ids))

    def _sphere_spots(self, rng: np.random.Generator) -> NDArray[np.float64]:
        """Return (K, 3) float64 sphere centres (m) in the prop frame, one layer on the floor."""
        prm = self.params
        pitch = 2.4 * prm.sphere_radius_m
        per_side = int(prm.pot_inner_m // pitch)
        cells = rng.choice(per_side * per_side, size=prm.sphere_count, replace=False)
        start = -(per_side - 1) * pitch / 2
        jitter = rng.uniform(-0.15, 0.15, size=(prm.sphere_count, 2)) * prm.sphere_radius_m
        xy = start + pitch * np.stack([cells // per_side, cells % per_side], axis=1) + jitter
        z = np.full((prm.sphere_count, 1), prm.wall_m + prm.sphere_radius_m)
        return np.hstack([xy, z])

    def _sphere(self, local_xyz: NDArray[np.float64]) -> int:
        """Create one sphere at ``local_xyz`` (m, prop frame) and return its id."""
        prm = self.params
        sphere = Part("sphere", (prm.sphere_radius_m, 0.0, 0.0))
        x, y, z = (float(v) for v in local_xyz)
        pose = compose(self.pose, Pose((x, y, z)))
        body_id = create_body(
            self.client_id, (sphere,), pose, prm.sphere_mass_kg, _BEAN, prm.sphere_friction
        )
        # A little rolling resistance so the spheres settle instead of rolling for ever.
        p.changeDynamics(
            body_id, -1, rollingFriction=1e-4, spinningFriction=1e-4, physicsClientId=self.client_id
        )
        return body_id

    def measure(self) -> dict[str, float]:
        """Return ``spheres_in_bowl``: how many sphere centres lie inside the bowl."""
        prm = self.params
        bowl = body_pose(self.client_id, self.bowl_id)
        local = to_local(bowl, body_positions(self.client_id, self.sphere_ids))
        half = prm.bowl_inner_m / 2
        inside = (np.abs(local[:, 0]) < half) & (np.abs(local[:, 1]) < half)
        band = (local[:, 2] > prm.wall_m) & (local[:, 2] < prm.wall_m + prm.bowl_height_m)
        return {"spheres_in_bowl": float(np.count_nonzero(inside & band))}

    @property
    def threshold(self) -> str:
        """What success requires."""
        return f"spheres_in_bowl >= {self.params.min_spheres}"

    def _passes(self, measured: Mapping[str, float]) -> bool:
        """At least N spheres in the bowl."""
        return measured["spheres_in_bowl"] >= self.params.min_spheres

    def target_position(self) -> tuple[float, float, float]:
        """The centre of the pot's floor layer of spheres, in the world (m): where to scoop."""
        prm = self.params
        x, y, z = compose(self.pose, Pose((0.0, 0.0, prm.wall_m + prm.sphere_radius_m))).position
        return (x, y, z)

    def bowl_position(self) -> tuple[float, float, float]:
        """The centre of the bowl's rim opening, in the world (m): where to pour."""
        prm = self.params
        rim = Pose((0.0, 0.0, prm.wall_m + prm.bowl_height_m))
        x, y, z = compose(self.bowl_pose, rim).position
        return (x, y, z)
