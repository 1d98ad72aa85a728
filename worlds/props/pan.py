"""The spatula's prop: a pancake-like disc lying in a fixed round pan, to be flipped over."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.pose import Pose
from toolsmith.worlds.props.base import Prop, PropParams
from toolsmith.worlds.props.shapes import (
    Part,
    body_pose,
    box,
    compose,
    create_body,
    cylinder,
    rotation_matrix,
    to_local,
)

_IRON = (0.15, 0.15, 0.17, 1.0)
_BATTER = (0.93, 0.78, 0.45, 1.0)


@dataclass(frozen=True)
class PanParams(PropParams):
    """Parameters of the pan prop (defaults in brackets).

    Attributes:
        pan_radius_m: outer radius of the pan [0.12].
        base_thickness_m: thickness of the flat base [0.008].
        wall_height_m: height of the low wall above the base [0.03].
        wall_thickness_m: thickness of the wall [0.006].
        wall_segments: number of flat boxes that make up the round wall [16].
        pancake_radius_m: radius of the disc [0.04].
        pancake_thickness_m: thickness of the disc [0.008].
        pancake_mass_kg: mass of the disc [0.03].
        pancake_friction: lateral friction of the disc [0.4].
        flipped_normal_z: the disc's normal z component must fall below this [-0.5].
    """

    ANY_SIGN = frozenset({"flipped_normal_z"})

    pan_radius_m: float = 0.12
    base_thickness_m: float = 0.008
    wall_height_m: float = 0.03
    wall_thickness_m: float = 0.006
    wall_segments: int = 16
    pancake_radius_m: float = 0.04
    pancake_thickness_m: float = 0.008
    pancake_mass_kg: float = 0.03
    pancake_friction: float = 0.4
    flipped_normal_z: float = -0.5

    def _check_relations(self) -> None:
        """The disc fits inside the wall, and the normal threshold is a cosine below 0."""
        inner = self.pan_radius_m - self.wall_thickness_m
        if self.pancake_radius_m >= inner:
            raise ScenarioError(
                f"pancake_radius_m: {self.pancake_radius_m} does not fit inside the pan's "
                f"inner radius {inner:g}"
            )
        if not -1.0 < self.flipped_normal_z < 0.0:
            raise ScenarioError(
                f"flipped_normal_z: expected a value in (-1, 0), got {self.flipped_normal_z}"
            )
        if self.wall_segments < 6:
            raise ScenarioError(f"wall_segments: expected at least 6, got {self.wall_segments}")


class PanProp(Prop):
    """A fixed round pan with a pancake-like disc lying in its middle, to be flipped.

    The pan is static (mass 0): a flat cylinder base and a low wall of ``wall_segments``
    boxes. The disc is a light thin cylinder lying flat on the base, its normal up.

    Threshold: success needs both ``pancake_normal_z < flipped_normal_z`` (-0.5: the disc's
    local z axis has turned more than 120 degrees from up, so it lies upside down rather than
    on edge or tilted against the wall) and ``pancake_in_pan == 1``: the disc's centre lies
    inside the wall's inner circle and between the base's top and the wall's top, so a disc
    thrown out of the pan, or still held up on the spatula, does not count.

    Getting under the disc: on the open floor a thin tool only pushes it along; pushed against
    the wall, the disc rides up onto the tool's tilted edge. In the tests a 2 mm plate tilted 8
    degrees does that, lifts, turns over about the disc's centre in 0.3 s and ends with
    ``pancake_normal_z`` below -0.9 and the disc in the pan.

    The prop frame is ``pose``: origin at the centre of the pan's bottom face, z up.
    """

    kind = "pan"
    params_type = PanParams

    params: PanParams

    def _build(self, rng: np.random.Generator | None) -> None:
        """Create the prop's bodies (see the class docstring)."""
        client_id, pose = self.client_id, self.pose
        prm = self.params
        self.pan_id = create_body(client_id, self._pan_parts(), pose, 0.0, _IRON, friction=0.5)
        disc_z = prm.base_thickness_m + prm.pancake_thickness_m / 2
        self.pancake_id = create_body(
            client_id,
            (cylinder(prm.pancake_radius_m, prm.pancake_thickness_m),),
            compose(pose, Pose((0.0, 0.0, disc_z))),
            prm.pancake_mass_kg,
            _BATTER,
            friction=prm.pancake_friction,
        )
        self.body_ids.extend((self.pan_id, self.pancake_id))

    def _pan_parts(self) -> list[Part]:
        """The base disc and the wall boxes, in the pan frame."""
        prm = self.params
        parts = [cylinder(prm.pan_radius_m, prm.base_thickness_m, (0, 0, prm.base_thickness_m / 2))]
        half_length = prm.pan_radius_m * math.tan(math.pi / prm.wall_segments)
        half = (prm.wall_thickness_m / 2, half_length, prm.wall_height_m / 2)
        radius = prm.pan_radius_m - prm.wall_thickness_m / 2
        z = prm.base_thickness_m + prm.wall_height_m / 2
        for k in range(prm.wall_segments):
            angle = 2 * math.pi * k / prm.wall_segments
            quaternion = (0.0, 0.0, math.sin(angle / 2), math.cos(angle / 2))
            centre = (radius * math.cos(angle), radius * math.sin(angle), z)
            parts.append(box(half, centre, quaternion))
        return parts

    def measure(self) -> dict[str, float]:
        """Return ``pancake_normal_z`` (world z of the disc's axis) and ``pancake_in_pan``."""
        prm = self.params
        disc = body_pose(self.client_id, self.pancake_id)
        normal_z = float(rotation_matrix(disc.quaternion)[2, 2])
        pan = body_pose(self.client_id, self.pan_id)
        x, y, z = to_local(pan, np.asarray([disc.position]))[0]
        inside = math.hypot(x, y) < prm.pan_radius_m - prm.wall_thickness_m
        above = prm.base_thickness_m < z < prm.base_thickness_m + prm.wall_height_m
        return {"pancake_normal_z": normal_z, "pancake_in_pan": float(inside and above)}

    @property
    def threshold(self) -> str:
        """What success requires."""
        return f"pancake_normal_z < {self.params.flipped_normal_z:g} and pancake_in_pan == 1"

    def _passes(self, measured: Mapping[str, float]) -> bool:
        """Flipped over and still in the pan."""
        flipped = measured["pancake_normal_z"] < self.params.flipped_normal_z
        return flipped and measured["pancake_in_pan"] == 1.0

    def target_position(self) -> tuple[float, float, float]:
        """The disc's centre in the world (m): where the spatula must get under."""
        x, y, z = body_pose(self.client_id, self.pancake_id).position
        return (x, y, z)
