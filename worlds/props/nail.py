"""The hammer's prop: a nail on a resisted prismatic joint in a fixed wooden block."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pybullet as p

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.props.base import Prop, PropParams
from toolsmith.worlds.props.shapes import (
    JointedLink,
    box,
    create_jointed_body,
    cylinder,
    resist_joint,
)

_WOOD = (0.72, 0.53, 0.32, 1.0)
_STEEL = (0.65, 0.67, 0.70, 1.0)


@dataclass(frozen=True)
class NailParams(PropParams):
    """Parameters of the nail prop (defaults in brackets).

    Attributes:
        block_size_m: side of the square block [0.08].
        block_height_m: height of the block [0.05].
        shaft_radius_m: radius of the shaft [0.003].
        shaft_length_m: length of the shaft [0.04].
        head_radius_m: radius of the head, the hammer's target [0.01].
        head_thickness_m: thickness of the head [0.003].
        protrusion_m: gap between the head's underside and the block top at the start; the
            most the nail can be driven (a joint limit) [0.02].
        nail_mass_kg: mass of the nail [0.1]. Heavier than a real nail on purpose: PyBullet's
            iterative solver under-applies the resistance when a much heavier body presses on
            a light link, and the nail creeps. At 0.1 kg a resting 1 kg weight creeps under
            0.3 mm in 1 s, and the driven depth after a hit matches the energy balance.
        resistance_n: the most force the wood's friction-like resistance exerts [30].
        depth_threshold_mm: how deep the nail must be driven for success [5].
    """

    block_size_m: float = 0.08
    block_height_m: float = 0.05
    shaft_radius_m: float = 0.003
    shaft_length_m: float = 0.04
    head_radius_m: float = 0.01
    head_thickness_m: float = 0.003
    protrusion_m: float = 0.02
    nail_mass_kg: float = 0.1
    resistance_n: float = 30.0
    depth_threshold_mm: float = 5.0

    def _check_relations(self) -> None:
        """The tip stays inside the block, and the threshold is reachable."""
        if self.shaft_length_m - self.protrusion_m >= self.block_height_m:
            raise ScenarioError(
                "shaft_length_m: the tip would leave the block's bottom "
                f"(shaft {self.shaft_length_m} - protrusion {self.protrusion_m} "
                f">= block height {self.block_height_m})"
            )
        if self.depth_threshold_mm >= 1000.0 * self.protrusion_m:
            raise ScenarioError(
                f"depth_threshold_mm: {self.depth_threshold_mm} mm is not below the "
                f"protrusion {1000.0 * self.protrusion_m:g} mm"
            )
        if self.head_radius_m <= self.shaft_radius_m:
            raise ScenarioError("head_radius_m: expected more than shaft_radius_m")


class NailProp(Prop):
    """A nail standing in a fixed block; success means it was driven at least D mm.

    The block is the fixed base of a multibody and the nail its one link, on a prismatic joint
    pointing down (joint position = depth driven, limited to ``[0, protrusion_m]``). A velocity
    motor with target 0 and maximum force ``resistance_n`` (F) resists like dry friction, so a
    load below F (a resting tool, gravity) never moves the nail; only an impact does.

    Threshold: ``nail_depth_mm >= depth_threshold_mm`` (D = 5 mm). Why: a head of mass m hitting
    at speed v drives the nail about d = E / (F - (m + m_nail) g), with E = m v^2 / 2 * m /
    (m + m_nail) left after the inelastic hit. Measured with the defaults (F = 30 N): a 0.4 kg
    steel head at 1 m/s drives 6 mm, a 0.5 kg head 8.7 mm, a 0.3 kg head 3.5 mm, and 0.4 kg at
    1.5 m/s 14 mm (the limit is 20 mm); a 0.02 kg foam head at 1.5 m/s drives under 0.1 mm.
    5 mm separates a real hammer blow from a light tap and from solver creep.

    Only the blow's momentum should count: a tool pushed on by more than F (minus its weight)
    drives the nail whatever its head, so a strike should not keep pressing through the head
    with the arm (e.g. a grasp constraint's max force above F).

    The prop frame is ``pose``: origin at the centre of the block's bottom face, z up.
    """

    kind = "nail"
    params_type = NailParams

    params: NailParams

    def _build(self, rng: np.random.Generator | None) -> None:
        """Create the prop's bodies (see the class docstring)."""
        self.body_id = self._make_body()
        self.body_ids.append(self.body_id)

    def _make_body(self) -> int:
        """Create the block and nail multibody and set the joint limit and resistance."""
        prm = self.params
        half = prm.block_height_m / 2
        block = box((prm.block_size_m / 2, prm.block_size_m / 2, half), (0.0, 0.0, half))
        nail = JointedLink(
            parts=(
                cylinder(prm.shaft_radius_m, prm.shaft_length_m, (0, 0, -prm.shaft_length_m / 2)),
                cylinder(prm.head_radius_m, prm.head_thickness_m, (0, 0, prm.head_thickness_m / 2)),
            ),
            offset=(0.0, 0.0, prm.block_height_m + prm.protrusion_m),
            mass_kg=prm.nail_mass_kg,
            joint_type=p.JOINT_PRISMATIC,
            axis=(0.0, 0.0, -1.0),
            rgba=_STEEL,
        )
        body_id = create_jointed_body(self.client_id, (block,), self.pose, _WOOD, nail)
        # Limits and limit force in separate calls: pybullet drops one of them otherwise.
        p.changeDynamics(
            body_id,
            0,
            jointLowerLimit=0.0,
            jointUpperLimit=prm.protrusion_m,
            physicsClientId=self.client_id,
        )
        resist_joint(self.client_id, body_id, prm.resistance_n)
        return body_id

    def measure(self) -> dict[str, float]:
        """Return ``nail_depth_mm``: how far the joint has moved down from the start."""
        depth_m = p.getJointState(self.body_id, 0, physicsClientId=self.client_id)[0]
        return {"nail_depth_mm": 1000.0 * float(depth_m)}

    @property
    def threshold(self) -> str:
        """What success requires."""
        return f"nail_depth_mm >= {self.params.depth_threshold_mm:g}"

    def _passes(self, measured: Mapping[str, float]) -> bool:
        """Driven at least the threshold depth."""
        return measured["nail_depth_mm"] >= self.params.depth_threshold_mm

    def target_position(self) -> tuple[float, float, float]:
        """The centre of the top of the nail head, in the world (m)."""
        state = p.getLinkState(self.body_id, 0, physicsClientId=self.client_id)
        x, y, z = (float(v) for v in state[4])
        return (x, y, z + self.params.head_thickness_m)
