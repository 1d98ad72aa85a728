"""Moving a held tool: where its points are in the hand's ``M`` frame, and carrying it safely.

A held tool is rigid in the frame ``M = hand * W`` (position, rotation). To put a tool point at
a world target with the tool turned to ``R_M``, the hand goes to ``target - R_M @ x_M``, where
``x_M`` is the point in ``M``: ideal (from the grip) before a turn, measured (from the bodies'
poses, which includes the small sag of the bounded hand constraint) for the precise last
centimetres. :func:`carry` lifts the tool to the safe height, turns the wrist there, crosses
the table collision-checked with the tool attached, and comes down above the target.
"""

from __future__ import annotations

import math
from collections.abc import Generator

import numpy as np
from numpy.typing import NDArray

from toolsmith.manipulation.collision import Attachment, CollisionChecker
from toolsmith.manipulation.skills.base import SkillBase, SkillFailed
from toolsmith.manipulation.skills.geometry import Vector, axis_angle, body_pose, matrix, to_world
from toolsmith.manipulation.skills.keyframes import Keyframe, PlannedMotion
from toolsmith.manipulation.skills.shape import tool_points
from toolsmith.manipulation.skills.tool import HeldTool
from toolsmith.worlds.layout import TABLE_TOP_Z_M


def frame_for_handle(held: HeldTool, handle_rotation: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the ``M`` rotation (3, 3) that turns the handle to ``handle_rotation`` (world)."""
    return handle_rotation @ matrix(held.grip_orientation)


def ideal_point(held: HeldTool, local: Vector) -> NDArray[np.float64]:
    """Return a handle-frame point (m) in ``M`` as the grip says it is (3,)."""
    grip = np.asarray(held.grip_position)
    return np.asarray(matrix(held.grip_orientation).T @ (np.asarray(local) - grip))


def measured_point(held: HeldTool, world: Vector) -> NDArray[np.float64]:
    """Return a world point (m) in the measured ``M`` frame (3,)."""
    position, rotation = held.hand_frame()
    return np.asarray(rotation.T @ (np.asarray(world, dtype=np.float64) - position))


def world_point(client_id: int, body: int, local: Vector) -> NDArray[np.float64]:
    """Return a body-frame point (m) in the world (3,)."""
    return to_world(body_pose(client_id, body), local)


def placed(rotation: NDArray[np.float64], point_m: Vector, target: Vector, yaw: float) -> Keyframe:
    """Return the keyframe that turns the tool to ``rotation`` with ``point_m`` on ``target``."""
    position = np.asarray(target, dtype=np.float64) - rotation @ np.asarray(point_m)
    return Keyframe.for_frame(position, rotation, yaw)


TURN_CLEARANCE_M = 0.03
"""The tool's lowest point stays this far above the table while the hand turns or crosses, m."""

COMFORT_RADIUS_M = 0.5
"""Horizontal distance from the robot base at which the hand works best over the table, m."""

RISE_M = 0.03
"""A carry first raises the hand at least this much, m."""


def comfortable(
    rotation: NDArray[np.float64], point_m: Vector, target: Vector
) -> NDArray[np.float64]:
    """Return ``rotation`` turned about world z so the hand works at a comfortable reach.

    With ``point_m`` on ``target`` the hand should be nearest :data:`COMFORT_RADIUS_M` from the
    robot base; turns go in 30 degree steps and the smallest wins ties within 2 cm.
    """
    best, best_error = rotation, math.inf
    for k in (0, 1, -1, 2, -2, 3, -3, 4, -4, 5, -5, 6):
        turned = axis_angle((0.0, 0.0, 1.0), k * math.pi / 6) @ rotation
        hand = np.asarray(target) - turned @ np.asarray(point_m)
        error = abs(math.hypot(hand[0], hand[1]) - COMFORT_RADIUS_M)
        if error < best_error - 0.02:
            best, best_error = turned, error
    return best


def safe_z(skill: SkillBase) -> float:
    """The hand height (m) for carrying tools over the table."""
    return TABLE_TOP_Z_M + skill.ctx.config.safe_height_m


def carry(
    skill: SkillBase, target: Keyframe, speed: float | None = None
) -> Generator[None, None, None]:
    """Bring the held tool from where it is to ``target`` over the table.

    The hand rises to the safe height (higher when the target is, or when the tool needs more
    room to turn without touching the table; see :func:`_rise` at the edge of reach), the wrist
    turns to ``target.wrist`` there, the hand crosses at the height the turned tool needs
    (each IK waypoint checked with the tool attached, else a planned collision-free path) and
    descends straight onto ``target`` (the arm is checked, not the tool, which is meant to
    reach the prop).
    """
    held = skill.held
    start = skill.keyframe()
    points = _held_points(skill, held)
    least = max(safe_z(skill), target.position[2])
    clear = max(least, start.position[2] + RISE_M)
    turn = _turn_height(points, start, target)
    height = max(clear, turn)
    up = yield from _rise(skill, start, height, max(least, turn))
    if up.position[2] < height:
        clear = max(least, up.position[2])
    turned = Keyframe(up.position, target.yaw, target.wrist)
    yield from skill.move([turned], checker=skill.arm_checker())
    height = max(clear, _turn_height(points, target, target))
    over = Keyframe((target.position[0], target.position[1], height), target.yaw, target.wrist)
    yield from _cross(skill, held, over, speed)
    yield from skill.move([target], speed=speed, checker=skill.arm_checker())


def _rise(
    skill: SkillBase, start: Keyframe, height: float, least: float
) -> Generator[None, None, Keyframe]:
    """Raise the hand straight to ``height``; return where it ended (a keyframe).

    At the edge of the arm's reach (a handle taken far out, the hand already high) the straight
    rise can be out of reach. The hand then stays where it is when it is already at ``least``,
    the height the crossing needs.

    Raises:
        SkillFailed: the rise is out of reach and the hand is below ``least``.
    """
    up = Keyframe((start.position[0], start.position[1], height), start.yaw, start.wrist)
    try:
        yield from skill.move([up], checker=skill.arm_checker())
    except SkillFailed:
        if start.position[2] < least:
            raise
        return start
    return up


def _held_points(skill: SkillBase, held: HeldTool) -> NDArray[np.float64]:
    """The held tool's sample points in its ``M`` frame."""
    part = skill.ctx.spec(held.join.part_name) if held.join is not None else None
    return tool_points(held, skill.ctx.spec(held.handle_name), part)


def _turn_height(points: NDArray[np.float64], start: Keyframe, end: Keyframe) -> float:
    """Return the hand height that keeps the turning tool 3 cm above the table.

    The turn from ``start``'s orientation to ``end``'s is sampled at nine points.
    """
    reach = 0.0
    for k in range(9):
        rotation = Keyframe.between(start, end, k / 8).frame()[1]
        reach = max(reach, -float(np.min((points @ rotation.T)[:, 2])))
    return TABLE_TOP_Z_M + TURN_CLEARANCE_M + reach


def _cross(
    skill: SkillBase, held: HeldTool, over: Keyframe, speed: float | None
) -> Generator[None, None, None]:
    """Move at the safe height to ``over``, keeping the tool clear of the objects."""
    ctx = skill.ctx
    attached = [Attachment.from_current(ctx.arm, body) for body in held.body_ids]
    obstacles = [b for b in ctx.obstacles if b not in held.body_ids]
    checker = CollisionChecker(ctx.client_id, ctx.arm, obstacles, attached, margin_m=0.005)
    planned = skill.plan([over], speed=speed, checker=checker)
    if not isinstance(planned, str):
        yield from skill.execute(planned)
        return
    plan = ctx.motion.to_pose(over.hand_pose(), ignore=held.body_ids, attached=attached)
    if plan.trajectory is None:
        raise SkillFailed(f"cannot carry the tool: {plan.reason}")
    yield from skill.execute(PlannedMotion(plan.trajectory, None, plan.reason))
