"""Picking up a handle: a top-down grasp on its handle part, then the bounded hand constraint.

The grasp point lies on the handle's long axis, at the centre of its ``handle``-role parts
moved a third of their length away from the join feature (magnet, tip or jaws), so the
feature end stays free; when the fingers would touch a neighbour there, points 2 and 4 cm
along the axis are tried. The fingers close across the long axis at a height that keeps their
tips 3 mm above the table; they must each feel at least ``GraspConfig.min_finger_force_n``
(the grasper's contact-force check) before the hand constraint of
:class:`~toolsmith.manipulation.skills.tool.HeldTool` takes the handle.
"""

from __future__ import annotations

import math
from collections.abc import Generator, Sequence

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from toolsmith.manipulation.grasping import TopDownGrasp
from toolsmith.manipulation.motion_generator import MotionGenerator
from toolsmith.manipulation.skills.base import SkillBase, SkillFailed
from toolsmith.manipulation.skills.context import TIME_STEP_S, SkillContext
from toolsmith.manipulation.skills.geometry import Vector, to_world
from toolsmith.manipulation.skills.keyframes import PlannedMotion
from toolsmith.manipulation.skills.tool import HeldTool
from toolsmith.manipulation.trajectory import Trajectory
from toolsmith.worlds.layout import TABLE_TOP_Z_M
from toolsmith.worlds.object_spec import ObjectSpec
from toolsmith.worlds.parts import local_aabb

FINGERTIP_BELOW_M = 0.0113
"""How far the Panda's fingertips reach below the grasp frame (panda_grasptarget), m."""

TIP_CLEARANCE_M = 0.003
"""Gap kept between the fingertips and the table while grasping, m."""

CLOSE_TIME_S = 0.5
"""Time given to the fingers to close on the handle, s."""

CLOSE_SPEED_M_S = 0.1
"""Finger closing speed, m/s (0.04 m of travel in 0.4 s)."""

LIFT_M = 0.10
"""Straight lift after the grasp, m."""

REGRIP_SHIFTS_M = (0.02, -0.02, 0.04, -0.04)
"""Shifts along the handle's long axis of the grasp points tried when the first is blocked, m."""

REGRIP_END_M = 0.015
"""A shifted grasp point stays this far inside the handle parts' ends, m."""


def grip_point(spec: ObjectSpec, feature: Vector | None) -> NDArray[np.float64]:
    """Return the grasp point (3,) in the handle's frame, m.

    Args:
        spec: the handle.
        feature: the join feature (magnet, tip, jaws) in the handle's frame, if any.
    """
    parts = spec.parts_with_role("handle") or spec.parts
    low, high = local_aabb(parts)
    centre = (low + high) / 2.0
    axis = int(np.argmax(spec.dimensions_m))
    if feature is None:
        return centre
    side = -1.0 if feature[axis] >= centre[axis] else 1.0
    length = float(high[axis] - low[axis])
    shift = min(0.35 * length, max(0.0, length / 2.0 - 0.02))
    point = centre.copy()
    point[axis] += side * shift
    point[(axis + 1) % 3] = point[(axis + 2) % 3] = 0.0
    return point


def grip_points(spec: ObjectSpec, feature: Vector | None) -> list[NDArray[np.float64]]:
    """Return the grasp points (3,) to try in turn, in the handle's frame, m.

    :func:`grip_point` first, then the points :data:`REGRIP_SHIFTS_M` from it along the long
    axis, nearest first, that stay :data:`REGRIP_END_M` inside the handle parts' ends.
    """
    first = grip_point(spec, feature)
    parts = spec.parts_with_role("handle") or spec.parts
    low, high = local_aabb(parts)
    axis = int(np.argmax(spec.dimensions_m))
    points = [first]
    for shift in REGRIP_SHIFTS_M:
        point = first.copy()
        point[axis] += shift
        if low[axis] + REGRIP_END_M <= point[axis] <= high[axis] - REGRIP_END_M:
            points.append(point)
    return points


VARIANT_SEED_STEP = 7919
"""A variant's motion planner is seeded this much further on per variant (other IK solutions)."""


def varied(points: Sequence[NDArray[np.float64]], variant: int) -> list[NDArray[np.float64]]:
    """Return the grasp points in the order ``variant`` tries them.

    Variant 0 is :func:`grip_points`'s order; variant ``v`` starts from point ``v`` (modulo their
    number), then the rest in turn.
    """
    start = variant % len(points)
    return [*points[start:], *points[:start]]


def grasp_handle(
    skill: SkillBase, name: str, feature: Vector | None = None, variant: int = 0
) -> Generator[None, None, HeldTool]:
    """Approach, grasp and lift the handle ``name``; it is then ``skill.ctx.held``.

    When the fingers cannot descend at the first grasp point (they would touch a neighbour),
    the next points of :func:`grip_points` are tried from above. ``variant`` > 0 is another way to
    take the handle, for a try after an execution failure: the points in another order
    (:func:`varied`; and when no motion reaches one, the next), for odd variants the hand turned
    half a turn first, and the motion planner seeded on (other inverse-kinematics solutions and
    paths); ``measured["grasp_variant"]`` records it. Variant 0 is the grasp the suites' truth
    was found with.

    Raises (inside the body):
        SkillFailed: when no motion reaches the handle or the fingers feel no grip.
    """
    if variant < 0:
        raise ValueError(f"grasp variant must be >= 0, got {variant}")
    ctx = skill.ctx
    body, spec = ctx.body(name), ctx.spec(name)
    careful = MotionGenerator(
        ctx.client_id, ctx.arm, ctx.obstacles, ctx.config.seed, TIME_STEP_S, margin_m=0.001
    )
    approach = ctx.grasper.config.approach_height_m
    motion = ctx.motion
    if variant:
        seed = ctx.config.seed + VARIANT_SEED_STEP * variant
        motion = MotionGenerator(ctx.client_id, ctx.arm, ctx.obstacles, seed, TIME_STEP_S)
        skill.measured["grasp_variant"] = float(variant)
    blocked: list[str] = []
    unreachable: list[str] = []
    for local in varied(grip_points(spec, feature), variant):
        grasp = _top_down_grasp(ctx, name, spec, local)
        skill.phase(f"approaching {name}")
        ctx.arm.open()
        turns = [grasp, _turned(grasp)]
        plan = _first_plan(motion, turns[::-1] if variant % 2 else turns, approach)
        if isinstance(plan, str):
            if not blocked and not variant:  # the usual grasp gives up at its first point
                raise SkillFailed(f"cannot reach {name}: {plan}")
            unreachable.append(plan)
            continue
        grasp, trajectory = plan
        yield from skill.execute(PlannedMotion(trajectory, None, "approach"))
        skill.phase(f"grasping {name}")
        descend = careful.linear(grasp.pose(), ignore=[body])
        if descend.trajectory is not None:
            break
        blocked.append(descend.reason)
    else:
        if not blocked:
            raise SkillFailed(f"cannot reach {name}: {unreachable[0]}")
        raise SkillFailed(f"cannot descend onto {name}: {blocked[0]}")
    if blocked:
        skill.measured["regrip_points"] = float(len(blocked))
    yield from skill.execute(PlannedMotion(descend.trajectory, None, "descend"))
    ctx.arm.close(ctx.grasper.config.grip_force_n, CLOSE_SPEED_M_S)
    yield from skill.wait(CLOSE_TIME_S)
    forces = ctx.grasper.finger_forces(body)
    skill.measured["grip_force_n"] = min(forces)
    if min(forces) < ctx.grasper.config.min_finger_force_n:
        raise SkillFailed(f"no grip on {name}: fingers feel {forces[0]:.1f} N / {forces[1]:.1f} N")
    held = HeldTool(ctx.arm, name, body, ctx.config.hand_force_n)
    ctx.held = held
    _hold_fingers(ctx.client_id, ctx.arm.body_id, ctx.arm.finger_indices)
    skill.phase(f"lifting {name}")
    yield from skill.move([skill.keyframe().moved((0.0, 0.0, LIFT_M))], checker=skill.arm_checker())
    return held


def _top_down_grasp(
    ctx: SkillContext, name: str, spec: ObjectSpec, local: NDArray[np.float64]
) -> TopDownGrasp:
    """The grasp at ``local`` (handle frame) with the fingers across the handle's long axis.

    Aimed where the handle is believed to lie (:meth:`SkillContext.frame_of`): its estimate
    when perception gave one, below the top it was seen at.
    """
    frame = ctx.frame_of(name)
    axis = frame[1][:, int(np.argmax(spec.dimensions_m))]
    point = to_world(frame, local)
    lowest = TABLE_TOP_Z_M + FINGERTIP_BELOW_M + TIP_CLEARANCE_M
    z = min(max(float(point[2]), lowest), ctx.top_z_of(name) - 0.002)
    return TopDownGrasp((float(point[0]), float(point[1]), z), math.atan2(axis[1], axis[0]))


def _turned(grasp: TopDownGrasp) -> TopDownGrasp:
    """The same grasp with the hand turned half a turn (the fingers swap sides)."""
    return TopDownGrasp(grasp.position, math.remainder(grasp.yaw + math.pi, 2 * math.pi))


def _first_plan(
    motion: MotionGenerator, grasps: Sequence[TopDownGrasp], approach_m: float
) -> tuple[TopDownGrasp, Trajectory] | str:
    """The first grasp whose pre-grasp pose has a collision-free motion, with that motion."""
    reasons = []
    for grasp in grasps:
        plan = motion.to_pose(grasp.pose(approach_m))
        if plan.trajectory is not None:
            return grasp, plan.trajectory
        reasons.append(plan.reason)
    return "; ".join(reasons)


def _hold_fingers(client_id: int, robot: int, fingers: tuple[int, int]) -> None:
    """Keep the fingers where they closed (the tool no longer collides with them)."""
    states = p.getJointStates(robot, fingers, physicsClientId=client_id)
    p.setJointMotorControlArray(
        robot,
        fingers,
        p.POSITION_CONTROL,
        targetPositions=[s[0] for s in states],
        forces=[20.0, 20.0],
        physicsClientId=client_id,
    )
