"""``release``: set down whatever the hand holds, where it lay, and return the arm home.

The hand may hold a handle (a join that failed after the grasp), a whole tool (a join that
worked) or a handle whose part came apart. Each body goes back to its rest pose, action part
first and then the handle: the tool is carried (collision-checked, by
:func:`manipulation.skills.transport.carry`) so that the body would rest at that pose, raised
until the tool's lowest point is 1 cm above the table, and let go there: the part with
``HeldTool.detach`` (the hand lifts the handle off it), the handle with ``HeldTool.let_go``
(the fingers open and the hand lifts). The rest poses are the caller's (e.g. where the objects
lay when the run began); a body without one goes back where the hand took it
(``HeldTool.taken_poses``). A part that came apart is already off the tool and stays where it
fell. The arm then returns to its home configuration along a collision-free path (a straight
joint move when none is found).

Expected outcomes are results: a body that cannot be carried to its rest pose is let go a few
centimetres above it, or where it is when the arm cannot get there either, and the reason
noted; with nothing in the hand the arm just goes home. The skill succeeds when the hand is
empty and the arm home; ``measured["home_error_rad"]`` is the largest joint's distance from
home at the end.
"""

from __future__ import annotations

from collections.abc import Generator, Mapping

import numpy as np

from toolsmith.manipulation.skills.base import SkillBase, SkillFailed
from toolsmith.manipulation.skills.context import TIME_STEP_S, SkillContext
from toolsmith.manipulation.skills.geometry import Frame, body_pose
from toolsmith.manipulation.skills.keyframes import Keyframe, PlannedMotion, plan_joint_move
from toolsmith.manipulation.skills.results import SkillResult
from toolsmith.manipulation.skills.shape import tool_points
from toolsmith.manipulation.skills.tool import HeldTool
from toolsmith.manipulation.skills.transport import carry
from toolsmith.worlds.layout import TABLE_TOP_Z_M

SET_DOWN_CLEARANCE_M = 0.01
"""The tool's lowest point is this far above the table when a body is let go, m."""

LIFT_M = 0.08
"""Straight lift after letting go, m."""

DROP_HEIGHTS_M = (0.0, 0.02, 0.05)
"""Heights above the set-down pose tried in turn when the arm cannot reach the pose itself, m."""

OPEN_TIME_S = 0.3
"""Time given to the fingers to open, s."""

HOME_TOLERANCE_RAD = 0.05
"""The arm is home when every joint is this close to the home configuration, rad."""


def object_poses(ctx: SkillContext) -> dict[str, Frame]:
    """Return every named object's pose now: the rest poses of a later release.

    Args:
        ctx: The skill context.

    Returns:
        Object name -> (position (3,) m, rotation (3, 3)), world frame.
    """
    return {name: body_pose(ctx.client_id, body) for name, body in ctx.bodies.items()}


class ReleaseSkill(SkillBase):
    """Set down whatever the hand holds at its rest pose and return the arm home.

    Args:
        ctx: The skill context.
        rest_poses: Object name -> where to set it down, (position (3,) m, rotation (3, 3)),
            world frame; a held body without one goes back where the hand took it.

    Raises:
        ManipulationError: A rest pose names an unknown object.
        ValueError: A rest pose is not a (3,) position and a (3, 3) rotation.
    """

    name = "release"

    def __init__(self, ctx: SkillContext, rest_poses: Mapping[str, Frame] | None = None) -> None:
        super().__init__(ctx)
        self.rest_poses = dict(rest_poses or {})
        for name, (position, rotation) in self.rest_poses.items():
            ctx.body(name)
            if np.shape(position) != (3,) or np.shape(rotation) != (3, 3):
                raise ValueError(
                    f"release: rest pose of {name!r}: expected a (3,) position and a (3, 3) "
                    f"rotation, got shapes {np.shape(position)} and {np.shape(rotation)}"
                )

    def _body(self) -> Generator[None, None, SkillResult]:
        held = self.ctx.held
        notes = ["nothing in the hand"] if held is None else (yield from self._set_down(held))
        home, at_home = yield from self._go_home()
        error = float(np.max(np.abs(self.ctx.arm.joint_positions() - self.ctx.arm.home)))
        self.measured["home_error_rad"] = error
        return self._outcome(at_home and error <= HOME_TOLERANCE_RAD, "; ".join([*notes, home]))

    def _set_down(self, held: HeldTool) -> Generator[None, None, list[str]]:
        """Set down the joined part (if intact), then the handle; the hand is empty after."""
        notes = []
        join = held.join
        if join is not None and held.broken is not None:
            held.detach()
            notes.append(f"{join.part_name} had come apart")
        elif join is not None:
            notes.append((yield from self._put_down(held, join.part_id, join.part_name)))
            held.detach()
            yield from self._lift()
        notes.append((yield from self._put_down(held, held.handle_id, held.handle_name)))
        held.let_go()
        self.ctx.held = None
        yield from self.wait(OPEN_TIME_S)
        yield from self._lift()
        return notes

    def _put_down(self, held: HeldTool, body: int, name: str) -> Generator[None, None, str]:
        """Carry the tool so ``body`` rests at its rest pose (raised to clear the table).

        When the arm cannot get there (a handle that slipped in the fingers puts the fingertips
        lower than when it was taken), the same pose a little higher is tried
        (:data:`DROP_HEIGHTS_M`), so the body drops flat onto its place rather than tumbling
        from wherever the hand is.
        """
        self.phase(f"setting down {name}")
        target = self._target(held, body, name)
        reasons = []
        for height in DROP_HEIGHTS_M:
            try:
                yield from carry(self, target.moved((0.0, 0.0, height)), speed=0.5)
            except SkillFailed as failure:
                reasons.append(failure.reason)
                continue
            yield from self.wait(0.1)
            if height == 0.0:
                return f"set {name} down"
            return f"set {name} down from {100 * height:.0f} cm higher ({reasons[0]})"
        return f"let go of {name} where it was ({reasons[0]})"

    def _target(self, held: HeldTool, body: int, name: str) -> Keyframe:
        """The keyframe whose tool frame puts ``body`` at its rest pose, above the table."""
        here = self.keyframe()
        m_position, m_rotation = here.frame()
        position, rotation = body_pose(self.ctx.client_id, body)
        in_m = (m_rotation.T @ (position - m_position), m_rotation.T @ rotation)
        rest_position, rest_rotation = self.rest_poses.get(name) or held.taken_poses[name]
        target_rotation = rest_rotation @ in_m[1].T
        target_position = rest_position - target_rotation @ in_m[0]
        part = held.join.part_name if held.join is not None else None
        points = tool_points(
            held, self.ctx.spec(held.handle_name), self.ctx.spec(part) if part else None
        )
        lowest = float(np.min((points @ target_rotation.T)[:, 2])) + float(target_position[2])
        lift = max(0.0, TABLE_TOP_Z_M + SET_DOWN_CLEARANCE_M - lowest)
        return Keyframe.for_frame(
            target_position + np.array([0.0, 0.0, lift]), target_rotation, here.yaw
        )

    def _lift(self) -> Generator[None, None, None]:
        """Lift the hand straight up (skipped when there is no room)."""
        self.phase("lifting the hand")
        try:
            yield from self.move([self.keyframe().moved((0.0, 0.0, LIFT_M))], speed=0.3)
        except SkillFailed:
            return

    def _go_home(self) -> Generator[None, None, tuple[str, bool]]:
        """Return home, collision-free if possible, else straight; a note and whether it did."""
        self.phase("returning home")
        ctx = self.ctx
        plan = ctx.motion.to_configuration(ctx.arm.home)
        if plan.trajectory is not None:
            motion: PlannedMotion | str = PlannedMotion(plan.trajectory, None, "home")
            note = "arm home"
        else:
            motion = plan_joint_move(ctx.arm, ctx.arm.home, 0.3, TIME_STEP_S)
            note = "arm home (straight joint move)"
        if isinstance(motion, str):
            return f"arm not home: {plan.reason}; {motion}", False
        try:
            yield from self.execute(motion)
        except SkillFailed as failure:
            return f"arm not home: {failure.reason}", False
        return note, True
