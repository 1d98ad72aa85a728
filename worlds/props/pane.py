"""The squeegee's prop: a pane on the table with dirt particles to be wiped off its edges."""

from __future__ import annotations

import math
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

_GLASS = (0.70, 0.85, 0.95, 0.6)
_DIRT = (0.35, 0.25, 0.15, 1.0)
_MAX_TRIES = 20_000
_MAX_TILT_DEG = 5.0
_ON_PANE_BAND_M = 0.02
_DIRT_GROUP = 0x20  # a bit Bullet leaves free (1 dynamic, 2 static, 4 kinematic, 8 debris)


@dataclass(frozen=True)
class PaneParams(PropParams):
    """Parameters of the pane prop (defaults in brackets).

    Attributes:
        pane_length_m: extent of the pane along the prop's x, the wiping direction [0.3].
        pane_width_m: extent of the pane along the prop's y [0.3].
        pane_thickness_m: thickness of the pane [0.006].
        tilt_deg: tilt about the prop's y axis, raising the -x edge; 0 lies flat [0]. At most
            5 degrees: PyBullet multiplies frictions (0.3 x 0.5 = 0.15), so the dirt would
            slide off by itself beyond about 8.5 degrees.
        particle_count: P, the dirt particles [40].
        particle_radius_m: radius of each grit ball [0.0025]. Grit much smaller than this gets
            pressed into the glass by a blade's edge (PyBullet's contact margins) and slips
            under it.
        particle_rolling_friction: rolling and spinning friction of the balls [0.01], so that
            they slide like grit instead of rolling away from the blade.
        particle_mass_kg: mass of each particle [0.002].
        particle_friction: lateral friction of the particles [0.3].
        dirt_margin_m: band along the pane's edges kept clear of dirt at the start [0.03].
        min_wiped_fraction: the share of particles that must leave the pane [0.6].
    """

    MAY_BE_ZERO = frozenset({"tilt_deg"})

    pane_length_m: float = 0.3
    pane_width_m: float = 0.3
    pane_thickness_m: float = 0.006
    tilt_deg: float = 0.0
    particle_count: int = 40
    particle_radius_m: float = 0.0025
    particle_rolling_friction: float = 0.01
    particle_mass_kg: float = 0.002
    particle_friction: float = 0.3
    dirt_margin_m: float = 0.03
    min_wiped_fraction: float = 0.6

    def _check_relations(self) -> None:
        """The tilt is gentle, the fraction is a share, and the dirt area is not empty."""
        if self.tilt_deg > _MAX_TILT_DEG:
            raise ScenarioError(
                f"tilt_deg: expected at most {_MAX_TILT_DEG:g}, got {self.tilt_deg}"
            )
        if self.min_wiped_fraction > 1.0:
            raise ScenarioError(
                f"min_wiped_fraction: expected a share in (0, 1], got {self.min_wiped_fraction}"
            )
        if 2 * self.dirt_margin_m >= min(self.pane_length_m, self.pane_width_m):
            raise ScenarioError("dirt_margin_m: leaves no room for dirt on the pane")


class PaneProp(Prop):
    """A fixed pane (a thin glass box) with P dirt particles lying on it, to be wiped off.

    The pane is static. The dirt is light, low-friction grit balls drawn uniformly over the pane
    inside ``dirt_margin_m`` of its edges (seeded), at least two diameters apart. Balls, that
    sleep while they rest and do not collide with each other: a ball touches the glass at one
    point where a flat disc or square keeps four, and forty awake discs kept the squeegee's
    simulation at 2-3x real time, below the 5x target.

    Threshold: ``dirt_wiped_fraction >= min_wiped_fraction`` (60 %). A particle counts as wiped
    when it is no longer on the pane: its centre, in the pane's frame, lies outside the pane's
    rectangle or more than 2 cm above its top face (lifted away). Why: a straight blade as wide
    as the pane sweeps nearly all the dirt over the far edge in one stroke; a narrow or toothed
    tool leaves the dirt beside its path or between its teeth (tests/worlds/test_props.py: one
    stroke of a 34 cm blade clears more than 90 %, of a 2 cm stick less than 20 %).
    60 % asks for a real wiping edge without demanding
    perfection.

    The prop frame is ``pose``: origin at the centre of the pane's footprint on the surface,
    z up; wiping runs along +x by convention (either way works for the check).
    """

    kind = "pane"
    params_type = PaneParams

    params: PaneParams

    def _build(self, rng: np.random.Generator | None) -> None:
        """Create the prop's bodies (see the class docstring)."""
        client_id, pose = self.client_id, self.pose
        prm = self.params
        tilt = math.radians(prm.tilt_deg)
        half = (prm.pane_length_m / 2, prm.pane_width_m / 2, prm.pane_thickness_m / 2)
        lift = half[2] * math.cos(tilt) + half[0] * math.sin(tilt)
        tilted = Pose((0.0, 0.0, lift), (0.0, math.sin(tilt / 2), 0.0, math.cos(tilt / 2)))
        self.pane_pose = compose(pose, tilted)
        self.pane_id = create_body(client_id, (box(half),), self.pane_pose, 0.0, _GLASS)
        spots = self._dirt_spots(seeded_rng(rng))
        self.particle_ids = [self._particle(xy) for xy in spots]
        self.body_ids.extend((self.pane_id, *self.particle_ids))

    def _dirt_spots(self, rng: np.random.Generator) -> NDArray[np.float64]:
        """Return (P, 2) float64 particle centres (m) in the pane frame, by rejection sampling."""
        prm = self.params
        half = np.array([prm.pane_length_m, prm.pane_width_m]) / 2 - prm.dirt_margin_m
        spacing = 4.0 * prm.particle_radius_m
        spots: list[NDArray[np.float64]] = []
        for _ in range(_MAX_TRIES):
            spot = rng.uniform(-half, half)
            if all(np.linalg.norm(spot - s) >= spacing for s in spots):
                spots.append(spot)
                if len(spots) == prm.particle_count:
                    return np.array(spots)
        raise ScenarioError(
            f"particle_count: could not place {prm.particle_count} particles on the pane; "
            "use fewer or smaller ones"
        )

    def _particle(self, pane_xy: NDArray[np.float64]) -> int:
        """Create one particle lying on the pane's top face at ``pane_xy`` (pane frame)."""
        prm = self.params
        z = prm.pane_thickness_m / 2 + prm.particle_radius_m
        local = Pose((float(pane_xy[0]), float(pane_xy[1]), z))
        body = create_body(
            self.client_id,
            (Part("sphere", (prm.particle_radius_m, 0.0, 0.0)),),
            compose(self.pane_pose, local),
            prm.particle_mass_kg,
            _DIRT,
            prm.particle_friction,
            can_sleep=True,
        )
        # Grit touches everything but other grit: a heap pushed ahead of the blade would
        # otherwise multiply the contacts per step several times over.
        p.setCollisionFilterGroupMask(
            body, -1, _DIRT_GROUP, ~_DIRT_GROUP & 0xFFFF, physicsClientId=self.client_id
        )
        p.changeDynamics(
            body,
            -1,
            rollingFriction=prm.particle_rolling_friction,
            spinningFriction=prm.particle_rolling_friction,
            physicsClientId=self.client_id,
        )
        return body

    def measure(self) -> dict[str, float]:
        """Return ``dirt_wiped_fraction``: the share of particles no longer on the pane."""
        prm = self.params
        pane = body_pose(self.client_id, self.pane_id)
        local = to_local(pane, body_positions(self.client_id, self.particle_ids))
        over = (np.abs(local[:, 0]) < prm.pane_length_m / 2) & (
            np.abs(local[:, 1]) < prm.pane_width_m / 2
        )
        top = prm.pane_thickness_m / 2
        near = (local[:, 2] > top) & (local[:, 2] < top + _ON_PANE_BAND_M)
        on_pane = np.count_nonzero(over & near)
        return {"dirt_wiped_fraction": 1.0 - float(on_pane) / len(self.particle_ids)}

    @property
    def threshold(self) -> str:
        """What success requires."""
        return f"dirt_wiped_fraction >= {self.params.min_wiped_fraction:g}"

    def _passes(self, measured: Mapping[str, float]) -> bool:
        """At least the threshold share of the dirt is off the pane."""
        return measured["dirt_wiped_fraction"] >= self.params.min_wiped_fraction

    def target_position(self) -> tuple[float, float, float]:
        """The middle of the pane's -x edge on its top face, in the world (m): where to start."""
        prm = self.params
        edge = Pose((-prm.pane_length_m / 2, 0.0, prm.pane_thickness_m / 2))
        x, y, z = compose(self.pane_pose, edge).position
        return (x, y, z)
