"""``join(action_part, handle)``: the arm holds the handle and attaches the action part to it.

Every kind starts the same way: the arm grasps the handle (:mod:`manipulation.skills.hold`)
and turns it with the virtual wrist so that its join feature faces the action part, which lies
on the table; the rules and strengths are in :mod:`manipulation.skills.attachments`.

- pierce: the screwdriver points down and its tip is lowered onto the middle of the part's top
  face. A pierceable part lets the tip in (the tip and the part stop colliding and the tip is
  driven 12 mm deep); anything else stops the tip, which presses with the bounded hand force,
  and the join fails with "tip does not pierce <material>".
- grasp: the tool turns so its jaws close across the part's thinnest axis, slides them over
  the part's edge and clamps it (:mod:`manipulation.skills.jaws`, which also says what is
  modelled of the catalogue's rigid, always-open jaws); a part thicker than the jaw width
  fails with "part does not fit the jaws".
- magnetic: the handle's magnet turns to face down and is brought onto the part's surface
  above the part's magnet; within 1 cm the magnets hold, otherwise the join fails.

Each join ends in a ``JOINT_FIXED`` constraint whose strength is monitored from then on.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import TYPE_CHECKING

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from toolsmith.manipulation.skills import attachments as rules
from toolsmith.manipulation.skills.base import PairSkill, SkillFailed
from toolsmith.manipulation.skills.context import SkillContext
from toolsmith.manipulation.skills.geometry import (
    DOWN,
    Vector,
    body_pose,
    rotation_between,
    to_world,
    up,
)
from toolsmith.manipulation.skills.hold import grasp_handle
from toolsmith.manipulation.skills.jaws import clamp, jaw_precheck
from toolsmith.manipulation.skills.results import SkillResult
from toolsmith.manipulation.skills.tool import HeldTool
from toolsmith.manipulation.skills.transport import (
    carry,
    comfortable,
    frame_for_handle,
    ideal_point,
    measured_point,
    placed,
    world_point,
)
from toolsmith.worlds.object_spec import ObjectSpec

if TYPE_CHECKING:
    from toolsmith.worlds.spectrometer import SpectrumReading

APPROACH_M = 0.05
"""The feature stops this far above (or before) its target before the slow final move, m."""

TIP_MARGIN_M = 0.002
"""A tip this close outside the part's box still counts as in it (the box is the part's extent)."""

CONTACT_SPEED = 0.15
"""Share of the joint limits for the final contact moves."""


class JoinSkill(PairSkill):
    """Attach ``action_part`` to ``handle``; the result carries the held tool."""

    name = "join"

    def __init__(self, ctx: SkillContext, action_part: str, handle: str, variant: int = 0) -> None:
        """Check the names; nothing moves before ``step``.

        Args:
            ctx: The skill context.
            action_part: The part attached to the handle.
            handle: The part the hand holds.
            variant: Which way to take the handle (:func:`~.hold.grasp_handle`); 0 is the
                usual, later ones are tried after an execution failure.

        Raises:
            ManipulationError: on an unknown object or when both names are the same.
            ValueError: on a negative variant.
        """
        super().__init__(ctx, action_part, handle)
        if variant < 0:
            raise ValueError(f"join: variant must be >= 0, got {variant}")
        self.kind = rules.join_kind(self.handle_spec)
        self.variant = variant

    def _body(self) -> Generator[None, None, SkillResult]:
        feature = self._precheck()
        held = self.ctx.held
        if held is not None and held.handle_name != self.handle_name:
            raise SkillFailed(f"the hand already holds {held.handle_name}")
        if held is None:
            held = yield from grasp_handle(self, self.handle_name, feature, self.variant)
        if held.join is not None:
            raise SkillFailed(f"{self.handle_name} already holds {held.join.part_name}")
        steps = {"pierce": self._pierce, "grasp": self._grasp, "magnetic": self._magnetic}
        reason = yield from steps[self.kind](held)
        self.phase("lifting the tool")
        yield from self.move([self.keyframe().moved((0.0, 0.0, 0.08))], speed=0.3)
        self.measured["strength_n"] = _strength(held)
        return self._outcome(True, reason, tool=held)

    def _outcome(
        self,
        success: bool,
        reason: str,
        spectrum: SpectrumReading | None = None,
        tool: HeldTool | None = None,
    ) -> SkillResult:
        """The result, carrying the held tool (also after a failed join that holds the handle)."""
        return super()._outcome(success, reason, spectrum, tool or self.ctx.held)

    def _precheck(self) -> NDArray[np.float64] | None:
        """Fail before moving when the pair lacks what the kind needs; return the feature."""
        handle, part = self.handle_spec, self.part_spec
        if self.kind == "magnetic":
            for spec in (handle, part):
                if not spec.magnets:
                    raise SkillFailed(f"no magnet on {spec.name}")
            return np.asarray(_far_magnet(handle))
        if self.kind == "pierce":
            tip = rules.tip_of(handle)
            if tip is None:
                raise SkillFailed(f"{handle.name} has no tip")
            return tip.point
        return jaw_precheck(handle, part, self.measured).centre

    # -- magnetic ---------------------------------------------------------------------------

    def _magnetic(self, held: HeldTool) -> Generator[None, None, str]:
        self.phase(f"bringing the magnet to {self.part_name}")
        magnet = np.asarray(_far_magnet(self.handle_spec))
        normal = rules.surface_normal(self.handle_spec.parts, magnet)
        target, part_magnet = self._magnet_target()
        point = ideal_point(held, magnet)
        rotation = comfortable(self._pointing(held, normal, DOWN), point, target)
        yaw = self.keyframe().yaw
        yield from carry(self, placed(rotation, point, target + up(APPROACH_M), yaw))
        point = measured_point(held, world_point(self.ctx.client_id, held.handle_id, magnet))
        kf = placed(rotation, point, target - up(0.002), self.keyframe().yaw)
        yield from self.move([kf], speed=CONTACT_SPEED)
        yield from self.wait(0.2)
        gap = float(
            np.linalg.norm(world_point(self.ctx.client_id, held.handle_id, magnet) - part_magnet)
        )
        self.measured["magnet_gap_mm"] = 1000 * gap
        if gap > rules.MAGNET_RANGE_M:
            yield from self.move([self.keyframe().moved((0, 0, APPROACH_M))], speed=0.3)
            raise SkillFailed(
                f"magnets {1000 * gap:.1f} mm apart (> {1000 * rules.MAGNET_RANGE_M:.0f} mm)"
            )
        pivot = world_point(self.ctx.client_id, held.handle_id, magnet)
        held.attach("magnetic", self.part_name, self.part_id, rules.MAGNET_STRENGTH_N, pivot)
        return f"{self.handle_name}'s magnet holds {self.part_name}'s, {1000 * gap:.1f} mm apart"

    def _magnet_target(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The surface above the part's most accessible magnet, and that magnet (world).

        The surface is where the part is believed to lie (its estimate); the magnet is where it
        truly is, since the magnets hold by where they are (physics scores the gap).
        """
        best: tuple[float, NDArray[np.float64], tuple[float, float, float]] | None = None
        for magnet in self.part_spec.magnets:
            point = to_world(self.ctx.frame_of(self.part_name), magnet)
            surface = self.ctx.surface_above(self.part_name, point)
            depth = float(np.linalg.norm(surface - point))
            if best is None or depth < best[0]:
                best = (depth, surface, magnet)
        assert best is not None
        return best[1], world_point(self.ctx.client_id, self.part_id, best[2])

    # -- pierce ----------------------------------------------------------------------------

    def _pierce(self, held: HeldTool) -> Generator[None, None, str]:
        self.phase(f"pressing the tip onto {self.part_name}")
        tip = rules.tip_of(self.handle_spec)
        assert tip is not None
        centre = self.ctx.frame_of(self.part_name)[0]
        target = self.ctx.surface_above(self.part_name, centre)
        rotation = comfortable(
            self._pointing(held, tip.axis, DOWN), ideal_point(held, tip.point), target
        )
        yaw = self.keyframe().yaw
        yield from carry(
            self, placed(rotation, ideal_point(held, tip.point), target + up(APPROACH_M), yaw)
        )
        point = measured_point(held, world_point(self.ctx.client_id, held.handle_id, tip.point))
        yield from self.move(
            [placed(rotation, point, target + up(0.003), self.keyframe().yaw)],
            speed=CONTACT_SPEED,
        )
        if not self.part_spec.pierceable:
            return (yield from self._blocked_tip(held, rotation, point, target))
        low = self.ctx.low_z_of(self.part_name)
        depth = min(rules.PIERCE_DEPTH_M, rules.PIERCE_SHARE * (float(target[2]) - low))
        held.ignore_pair(held.handle_id, self.part_id)
        yield from self.move(
            [placed(rotation, point, target - up(depth), self.keyframe().yaw)], speed=0.05
        )
        yield from self.wait(0.2)
        self.measured["pierce_depth_mm"] = 1000 * depth
        missed = self._tip_outside(held, tip.point)
        if missed > 0.0:
            held.restore_pair(held.handle_id, self.part_id)
            yield from self.move([self.keyframe().moved((0, 0, APPROACH_M))], speed=0.3)
            raise SkillFailed(f"the tip missed {self.part_name} ({1000 * missed:.0f} mm beside it)")
        strength = rules.pierce_strength(self.part_spec)
        tip_world = world_point(self.ctx.client_id, held.handle_id, tip.point)
        held.attach("pierce", self.part_name, self.part_id, strength, tip_world)
        return (
            f"{self.handle_name}'s tip is {1000 * depth:.0f} mm into {self.part_name} "
            f"({self.part_spec.material})"
        )

    def _tip_outside(self, held: HeldTool, tip: Vector) -> float:
        """How far (m) the tip truly is outside the part's box (0 inside): physics scores it."""
        position, rotation = body_pose(self.ctx.client_id, self.part_id)
        local = rotation.T @ (world_point(self.ctx.client_id, held.handle_id, tip) - position)
        low, high = self.part_spec.aabb_local
        outside = np.maximum(low - TIP_MARGIN_M - local, local - high - TIP_MARGIN_M)
        return float(np.linalg.norm(np.maximum(outside, 0.0)))

    def _blocked_tip(
        self,
        held: HeldTool,
        rotation: NDArray[np.float64],
        point: NDArray[np.float64],
        target: NDArray[np.float64],
    ) -> Generator[None, None, str]:
        """Press the tip on a part it cannot pierce, measure the force, and back off."""
        yield from self.move(
            [placed(rotation, point, target - up(0.006), self.keyframe().yaw)], speed=0.05
        )
        yield from self.wait(0.3)
        contacts = p.getContactPoints(
            held.handle_id, self.part_id, physicsClientId=self.ctx.client_id
        )
        force = float(sum(c[9] for c in contacts))
        self.measured["press_force_n"] = force
        yield from self.move([self.keyframe().moved((0, 0, APPROACH_M))], speed=0.3)
        raise SkillFailed(
            f"tip does not pierce {self.part_spec.material} (pressed on {self.part_name} "
            f"with {force:.1f} N)"
        )

    # -- grasp -----------------------------------------------------------------------------

    def _grasp(self, held: HeldTool) -> Generator[None, None, str]:
        return (yield from clamp(self, held))

    # -- shared ----------------------------------------------------------------------------

    def _pointing(
        self, held: HeldTool, local_axis: NDArray[np.float64], world_dir: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """The M rotation that turns the handle's ``local_axis`` onto ``world_dir``."""
        rotation = body_pose(self.ctx.client_id, held.handle_id)[1]
        long_axis = rotation[:, int(np.argmax(self.handle_spec.dimensions_m))]
        turn = rotation_between(rotation @ local_axis, world_dir, fallback_axis=long_axis)
        return frame_for_handle(held, turn @ rotation)


def _strength(held: HeldTool) -> float:
    """The strength (N) of the held tool's join (0 without one)."""
    return held.join.strength_n if held.join is not None else 0.0


def _far_magnet(handle: ObjectSpec) -> tuple[float, float, float]:
    """The handle's magnet farthest from its centre of mass (the free end of a stick)."""
    return max(handle.magnets, key=lambda m: float(np.linalg.norm(m)))
