"""The screwdriver's prop: a slotted screw head on a revolute joint with friction torque."""

from __future__ import annotations

import math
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
_BRASS = (0.80, 0.65, 0.25, 1.0)


@dataclass(frozen=True)
class ScrewParams(PropParams):
    """Parameters of the screw prop (defaults in brackets).

    Attributes:
        block_size_m: side of the square block [0.08].
        block_height_m: height of the block [0.04].
        head_radius_m: radius of the screw head [0.015].
        head_thickness_m: thickness of the head disc [0.006].
        slot_width_m: width of the slot between the two ridges [0.004].
        ridge_width_m: width of each ridge beside the slot [0.006].
        ridge_height_m: height of the ridges, the slot's depth [0.004].
        screw_mass_kg: mass of the head [0.05] (kept near a tool's mass for the solver).
        friction_torque_nm: the most torque the thread's friction exerts [0.3].
        turn_threshold_deg: how far the screw must turn for success [90].
    """

    block_size_m: float = 0.08
    block_height_m: float = 0.04
    head_radius_m: float = 0.015
    head_thickness_m: float = 0.006
    slot_width_m: float = 0.004
    ridge_width_m: float = 0.006
    ridge_height_m: float = 0.004
    screw_mass_kg: float = 0.05
    friction_torque_nm: float = 0.3
    turn_threshold_deg: float = 90.0

    def _check_relations(self) -> None:
        """The ridges fit on the head."""
        if self.slot_width_m / 2 + self.ridge_width_m >= self.head_radius_m:
            raise ScenarioError(
                "slot_width_m: the slot and ridges are wider than the head "
                f"({self.slot_width_m} / 2 + {self.ridge_width_m} >= {self.head_radius_m})"
            )


class ScrewProp(Prop):
    """A slotted screw head on a fixed block; success means it was turned at least theta.

    The block is the fixed base of a multibody and the head its one link, on a revolute joint
    about the vertical axis. Two boxes on top of the head form the slot, along the prop's x axis
    at the start. A velocity motor with target 0 and maximum torque ``friction_torque_nm``
    (tau_f) acts as the thread's friction.

    Threshold: ``screw_turn_deg >= turn_threshold_deg`` (theta = 90 degrees, either direction).
    Why: a blade in the slot pushes on the ridges' side faces, so the torque it passes on is
    limited only by the arm's wrist (several N·m), far above tau_f = 0.3 N·m. A tool that
    cannot enter the slot can only rub on the top (PyBullet's combined friction 0.25 over about
    a 1 cm radius): pressing with 20 N turns it under a degree, 50 N about 12 degrees, and only
    about 100 N, beyond a Panda's payload force, a full quarter turn.
    A quarter turn is far beyond any jitter of the joint (well under a degree at rest).

    The prop frame is ``pose``: origin at the centre of the block's bottom face, z up.
    """

    kind = "screw"
    params_type = ScrewParams

    params: ScrewParams

    def _build(self, rng: np.random.Generator | None) -> None:
        """Create the prop's bodies (see the class docstring)."""
        self.body_id = self._make_body()
        self.body_ids.append(self.body_id)

    def _make_body(self) -> int:
        """Create the block and screw-head multibody and set its friction torque."""
        prm = self.params
        half = prm.block_height_m / 2
        block = box((prm.block_size_m / 2, prm.block_size_m / 2, half), (0.0, 0.0, half))
        ridge_half = (0.9 * prm.head_radius_m, prm.ridge_width_m / 2, prm.ridge_height_m / 2)
        ridge_y = prm.slot_width_m / 2 + prm.ridge_width_m / 2
        ridge_z = prm.head_thickness_m + prm.ridge_height_m / 2
        head = JointedLink(
            parts=(
                cylinder(prm.head_radius_m, prm.head_thickness_m, (0, 0, prm.head_thickness_m / 2)),
                box(ridge_half, (0.0, ridge_y, ridge_z)),
                box(ridge_half, (0.0, -ridge_y, ridge_z)),
            ),
            offset=(0.0, 0.0, prm.block_height_m),
            mass_kg=prm.screw_mass_kg,
            joint_type=p.JOINT_REVOLUTE,
            axis=(0.0, 0.0, 1.0),
            rgba=_BRASS,
        )
        body_id = create_jointed_body(self.client_id, (block,), self.pose, _WOOD, head)
        resist_joint(self.client_id, body_id, prm.friction_torque_nm)
        return body_id

    def _angle_rad(self) -> float:
        """The joint angle (rad) turned from the start, signed (counter-clockwise positive)."""
        return float(p.getJointState(self.body_id, 0, physicsClientId=self.client_id)[0])

    def measure(self) -> dict[str, float]:
        """Return ``screw_turn_deg``: the magnitude of the angle turned from the start."""
        return {"screw_turn_deg": abs(math.degrees(self._angle_rad()))}

    @property
    def threshold(self) -> str:
        """What success requires."""
        return f"screw_turn_deg >= {self.params.turn_threshold_deg:g} (either direction)"

    def _passes(self, measured: Mapping[str, float]) -> bool:
        """Turned at least the threshold angle."""
        return measured["screw_turn_deg"] >= self.params.turn_threshold_deg

    def target_position(self) -> tuple[float, float, float]:
        """The centre of the slot (half-way up the ridges), in the world (m)."""
        state = p.getLinkState(self.body_id, 0, physicsClientId=self.client_id)
        x, y, z = (float(v) for v in state[4])
        prm = self.params
        return (x, y, z + prm.head_thickness_m + prm.ridge_height_m / 2)

    def slot_yaw(self) -> float:
        """The slot's current direction: the yaw (rad) of the screw head's x axis in the world."""
        quaternion = p.getLinkState(self.body_id, 0, physicsClientId=self.client_id)[5]
        x, y, z, w = quaternion
        return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
