"""Woodworking tool motions: ``hit`` a nail with a swing, ``screw`` a slotted screw with a twist.

hit: the tool keeps the orientation it was joined in and is carried so the head's lowest face
is over the nail head. The blow is a swing: a straight line in joint space through the impact
configuration, along the joint velocity that drives the head straight down fastest within the
Panda's velocity limits (:func:`fastest_direction`, a small linear programme), from the head
25 cm above the nail to as far below it as the hand can go without reaching the nail's block
(17 cm for a long hammer), timed by toppra at the full limits. Between the joint limits and the
room to brake, the head meets a good hammer's nail at about 1.4 m/s. The blow is not a press:
the hand constraint (10 N) is weaker than the nail's 30 N resistance, so what drives the nail
is the momentum of the tool at impact; a light foam head barely moves it. The impact speed
(the head's downward speed when it first touches the nail) is reported.

screw: the tool is turned so the action part hangs below the grip with its widest horizontal
extent along the slot (``SkillContext.slot_yaw``), lowered until its lowest edge presses 1.5 mm
into the slot with at most the hand force, and the last arm joint turns 150 degrees (a straight
joint-space move timed by toppra at a fifth of the limits). The slot is twice as wide as a
coin, so part of the turn is play: a coin in pliers turns the screw about 110 degrees.

Both aim at the prop's moving part as perceived (``SkillContext.prop_target`` and
``slot_yaw``: the nail head, which sinks as it is driven, and the slot, which turns); the
simulator's truth only where the context may aim at it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Generator

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from toolsmith.manipulation.arm import PandaArm
from toolsmith.manipulation.kinematics import JointStateSaver, forward_kinematics, solve_ik
from toolsmith.manipulation.skills.base import SkillFailed
from toolsmith.manipulation.skills.context import TIME_STEP_S
from toolsmith.manipulation.skills.geometry import matrix, up
from toolsmith.manipulation.skills.keyframes import Keyframe, PlannedMotion
from toolsmith.manipulation.skills.task_motion import MotionSkill, across, hanging
from toolsmith.manipulation.skills.tool import HeldTool
from toolsmith.manipulation.skills.transport import carry, placed
from toolsmith.manipulation.trajectory import Trajectory, time_parameterize
from toolsmith.worlds.props.base import Prop
from toolsmith.worlds.props.screw import ScrewProp

STRIKE_HEIGHT_M = 0.25
"""Height of the head's lowest face above the nail head before the swing, m."""

STRIKE_OVERSHOOT_M = 0.17
"""How far below the nail head the swing's path goes while it brakes, m."""

HAND_CLEARANCE_M = 0.038
"""The hand stays this far above the nail head during the swing (the nail's
block is 23 mm below its head), so the head overshoots less on short tools, m."""

TWIST_RAD = math.radians(150.0)
"""How far the last joint turns the screw blade (the slot's play takes part of it)."""


def hit(skill: MotionSkill, tool: HeldTool, nail: Prop) -> Generator[None, None, None]:
    """Swing the head down onto the nail head."""
    skill.phase("raising the head over the nail")
    frame = tool.hand_frame()[1]
    target = skill.ctx.prop_target(nail)
    shape = skill.shape(tool)
    above = target + up(STRIKE_HEIGHT_M)
    yield from carry(skill, placed(frame, shape.lowest(frame), above, skill.keyframe().yaw))
    face = skill.shape(tool).lowest(frame)
    impact = placed(frame, face, target, skill.keyframe().yaw)
    swing = _swing(skill, impact, frame @ face, target[2])
    skill.phase("swinging the head onto the nail")
    yield from skill.move_joints(swing.positions[0], 0.3)
    watch = _ImpactWatch(tool, nail.body_ids)
    yield from skill.execute(PlannedMotion(swing, None, "swing"), on_step=watch)
    skill.measured["impact_speed_m_s"] = watch.speed_m_s
    skill.phase("lifting the head")
    yield from skill.move([skill.keyframe().moved((0, 0, STRIKE_HEIGHT_M))], speed=0.5)


def _swing(
    skill: MotionSkill, impact: Keyframe, head_offset: NDArray[np.float64], nail_z: float
) -> Trajectory:
    """Return the fastest blow as a joint trajectory.

    A straight joint-space line through the impact configuration, along the joint velocity
    that drives the head straight down fastest (:func:`fastest_direction`), from the head
    STRIKE_HEIGHT_M above the nail to the overshoot below it, timed at the full limits.
    """
    arm = skill.ctx.arm
    q_impact = _ik_or_fail(arm, impact)
    direction = fastest_direction(arm, q_impact, head_offset, np.array([0.0, 0.0, -1.0]))
    start = _reach(arm, q_impact, direction, head_offset, nail_z + STRIKE_HEIGHT_M)
    overshoot = min(STRIKE_OVERSHOOT_M, float(-head_offset[2]) - HAND_CLEARANCE_M)
    end = _reach(arm, q_impact, direction, head_offset, nail_z - overshoot)
    path = [q_impact + start * direction, q_impact, q_impact + end * direction]
    trajectory = time_parameterize(
        path, arm.velocity_limits, arm.acceleration_limits, arm.joint_names, TIME_STEP_S
    )
    if trajectory is None:
        raise SkillFailed("the swing is infeasible under the joint limits")
    return trajectory


class _ImpactWatch:
    """Records the action part's downward speed on its first contact with the prop."""

    def __init__(self, tool: HeldTool, bodies: list[int]) -> None:
        self.tool, self.bodies = tool, bodies
        self.speed_m_s = 0.0
        self._last = 0.0
        self._seen = False

    def __call__(self) -> None:
        part = self.tool.part_id
        if self._seen or part is None:
            return
        cid = self.tool.client_id
        if any(p.getContactPoints(part, body, physicsClientId=cid) for body in self.bodies):
            self.speed_m_s, self._seen = self._last, True
            return
        self._last = -float(p.getBaseVelocity(part, physicsClientId=cid)[0][2])


def screw(skill: MotionSkill, tool: HeldTool, screw_prop: Prop) -> Generator[None, None, None]:
    """Put the part's edge in the slot and turn the last joint."""
    assert isinstance(screw_prop, ScrewProp)
    skill.phase("aligning the blade with the slot")
    shape = skill.shape(tool)
    frame = hanging(tool.hand_frame()[1], shape)
    slot_yaw = skill.ctx.slot_yaw(screw_prop)
    slot = np.array([math.cos(slot_yaw), math.sin(slot_yaw), 0.0])
    frame = across(shape, frame, np.cross([0.0, 0.0, 1.0], slot))
    target = skill.ctx.prop_target(screw_prop)
    floor = target - up(screw_prop.params.ridge_height_m / 2)
    yaw = skill.keyframe().yaw
    yield from carry(skill, placed(frame, shape.lowest(frame), floor + up(0.05), yaw))
    edge = skill.shape(tool).lowest(frame)
    skill.phase("lowering the blade into the slot")
    yaw = skill.keyframe().yaw
    yield from skill.move([placed(frame, edge, floor + up(0.006), yaw)], speed=0.2)
    yield from skill.move([placed(frame, edge, floor - up(0.0015), yaw)], speed=0.05)
    skill.phase("turning the screw")
    yield from _twist(skill, TWIST_RAD)
    skill.phase("lifting the blade")
    yield from skill.move([skill.keyframe().moved((0, 0, 0.08))], speed=0.2)


def _twist(skill: MotionSkill, angle: float) -> Generator[None, None, None]:
    """Turn the last arm joint by ``angle`` (whichever way its limits leave room)."""
    arm = skill.ctx.arm
    goal = arm.joint_positions()
    goal[-1] += angle if arm.upper_limits[-1] - goal[-1] >= angle else -angle
    yield from skill.move_joints(goal, 0.2)


def fastest_direction(
    arm: PandaArm,
    q: NDArray[np.float64],
    offset: NDArray[np.float64],
    direction: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Return the unit joint velocity (7,) that moves a hand-held point fastest along a line.

    The point is ``offset`` (world, from the hand) and the line the world ``direction``; the
    speed is limited by the joint velocity limits.

    It solves ``max s  s.t.  J qd = s * direction, |qd| <= limits`` (J: the point's linear
    Jacobian) by visiting the vertices of the feasible set: three joints' velocities are
    solved for, the others sit at a limit. Joints that do not move the point are held still.
    """
    jacobian = _point_jacobian(arm, q, offset)
    limits = arm.velocity_limits
    useful = [j for j in range(7) if float(np.linalg.norm(jacobian[:, j])) > 1e-4]
    best_speed, best = 0.0, np.zeros(7)
    for free in itertools.combinations(useful, 2):
        fixed = [j for j in useful if j not in free]
        system = np.column_stack([jacobian[:, free[0]], jacobian[:, free[1]], -direction])
        if abs(np.linalg.det(system)) < 1e-9:
            continue
        for signs in itertools.product((-1.0, 1.0), repeat=len(fixed)):
            pinned = np.asarray(signs) * limits[fixed]
            solution = np.linalg.solve(system, -jacobian[:, fixed] @ pinned)
            if solution[2] > best_speed and np.all(
                np.abs(solution[:2]) <= limits[list(free)] + 1e-9
            ):
                best_speed = float(solution[2])
                best = np.zeros(7)
                best[fixed], best[list(free)] = pinned, solution[:2]
    if best_speed <= 0.0:
        raise SkillFailed("no joint motion drives the head down")
    return best / float(np.linalg.norm(best))


def _point_jacobian(
    arm: PandaArm, q: NDArray[np.float64], offset: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The (3, 7) linear Jacobian of the point ``offset`` (world vector from the hand) at ``q``."""
    cid = arm.client_id
    with JointStateSaver(cid, arm.body_id):
        arm.set_joint_positions(q)
        state = p.getLinkState(
            arm.body_id, arm.ee_link, computeForwardKinematics=True, physicsClientId=cid
        )
        local = matrix(state[5]).T @ offset
        positions = [
            p.getJointState(arm.body_id, j, physicsClientId=cid)[0] for j in arm.movable_joints
        ]
        zeros = [0.0] * len(positions)
        linear, _ = p.calculateJacobian(
            arm.body_id, arm.ee_link, local.tolist(), positions, zeros, zeros, physicsClientId=cid
        )
    slots = [arm.movable_joints.index(j) for j in arm.joint_indices]
    return np.asarray(linear, dtype=np.float64)[:, slots]


def _reach(
    arm: PandaArm,
    q: NDArray[np.float64],
    direction: NDArray[np.float64],
    offset: NDArray[np.float64],
    goal_z: float,
) -> float:
    """Return how far (rad) along ``direction`` from ``q`` the head comes to ``goal_z``.

    Negative (backwards) when ``goal_z`` is above the head; kept inside the joint limits.
    """
    sign = -1.0 if goal_z > _head_height(arm, q, offset, q) else 1.0
    low, high = 0.0, 1.5
    for _ in range(25):
        middle = (low + high) / 2.0
        z = _head_height(arm, q + sign * middle * direction, offset, q)
        if (z < goal_z) == (sign < 0.0):
            low = middle
        else:
            high = middle
    reach = high
    while reach > 0.02 and not arm.within_limits(q + sign * reach * direction):
        reach *= 0.9
    if reach <= 0.02:
        raise SkillFailed("no room to swing")
    return sign * reach


def _head_height(
    arm: PandaArm,
    q: NDArray[np.float64],
    offset: NDArray[np.float64],
    reference: NDArray[np.float64] | None = None,
) -> float:
    """Return the head's height (m) at ``q`` (the head turns with the hand)."""
    base = forward_kinematics(arm, q if reference is None else reference)
    pose = forward_kinematics(arm, q)
    rotation = matrix(pose.quaternion) @ matrix(base.quaternion).T
    return float(pose.position[2] + (rotation @ offset)[2])


def _ik_or_fail(arm: PandaArm, keyframe: Keyframe) -> NDArray[np.float64]:
    q = solve_ik(arm, keyframe.hand_pose(), restarts=4, q_seed=arm.joint_positions())
    if q is None:
        raise SkillFailed("the impact pose is unreachable")
    return q
