"""Hand keyframes (position, yaw, virtual wrist) and their joint trajectories, timed with toppra.

A :class:`Keyframe` is a pose of the hand pointing down plus the virtual wrist rotation ``W``
(see :mod:`manipulation.skills.tool`). :func:`plan_keyframes` interpolates a sequence of
keyframes (straight lines, linear yaw, slerped wrist), solves IK every centimetre, and times the
seven joints and the wrist angle together with :func:`manipulation.trajectory.time_parameterize`
under the Panda's limits (scaled by ``speed``) and the wrist's own limits. The result is a
7-joint :class:`~manipulation.trajectory.Trajectory` for the executor and a
:class:`WristSchedule` that gives ``W`` at every instant of it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from toolsmith.manipulation.arm import PandaArm
from toolsmith.manipulation.collision import CollisionChecker
from toolsmith.manipulation.kinematics import solve_ik
from toolsmith.manipulation.motion_generator import MAX_IK_JUMP_RAD
from toolsmith.manipulation.skills.geometry import (
    Quat,
    Vec3,
    Vector,
    best_yaw,
    make_pose,
    matrix,
    nearest_angle,
    quaternion,
    rotation_angle,
    top_down,
)
from toolsmith.manipulation.trajectory import Trajectory, stop_motion, time_parameterize
from toolsmith.worlds.pose import Pose

STEP_M = 0.03
"""Largest hand translation between IK waypoints of a free motion, m."""

FINE_STEP_M = 0.01
"""Largest hand translation between IK waypoints of a slow (contact) motion, m: the spline
through the waypoints then follows the straight line closely while a blade presses on a
surface."""

SLOW_SPEED = 0.3
"""Motions at most this share of the joint limits are contact motions (fine waypoints)."""

STEP_RAD = math.radians(8.0)
"""Largest yaw or wrist rotation between IK waypoints, rad."""

WRIST_JOINT = "virtual_wrist"


@dataclass(frozen=True)
class Keyframe:
    """A hand pose pointing down and a virtual wrist rotation.

    Attributes:
        position: the grasp frame's origin in the world, m.
        yaw: the hand's rotation about world z, rad (see :func:`geometry.top_down`).
        wrist: the wrist rotation ``W`` in the hand frame, quaternion (x, y, z, w).
    """

    position: Vec3
    yaw: float
    wrist: Quat

    def hand_pose(self) -> Pose:
        """The grasp frame's pose (pointing down)."""
        return make_pose(self.position, top_down(self.yaw))

    def frame(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The tool-carrying frame ``M = hand * W``: (position (3,), rotation (3, 3))."""
        return np.asarray(self.position), top_down(self.yaw) @ matrix(self.wrist)

    @classmethod
    def for_frame(
        cls, position: Vector, rotation: NDArray[np.float64], yaw_reference: float
    ) -> Keyframe:
        """Return the keyframe whose ``M`` frame is (``position``, ``rotation``).

        The arm takes the yaw closest to ``rotation`` and the wrist the rest, so the wrist
        turns as little as possible; but the hand turns at most a quarter turn from
        ``yaw_reference`` (its last joint has limits), the wrist taking a half turn instead.
        """
        yaw = nearest_angle(best_yaw(rotation), yaw_reference)
        if abs(yaw - yaw_reference) > math.pi / 2:
            yaw = nearest_angle(yaw + math.pi, yaw_reference)
        x, y, z = (float(v) for v in position)
        return cls((x, y, z), yaw, quaternion(top_down(yaw).T @ rotation))

    @staticmethod
    def between(a: Keyframe, b: Keyframe, fraction: float) -> Keyframe:
        """The keyframe ``fraction`` (0 to 1) of the way from ``a`` to ``b`` (as motions go)."""
        pose, wrist = _between(a, b, fraction)
        return Keyframe(pose.position, a.yaw + fraction * (b.yaw - a.yaw), wrist)

    def flipped(self) -> Keyframe:
        """Return the same tool pose with the hand turned half a turn about its axis.

        The wrist turns half a turn back, so the tool does not move: another way to reach the
        pose when the last joint runs out of range.
        """
        half_turn = np.array([[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]])
        yaw = self.yaw + (math.pi if self.yaw <= 0.0 else -math.pi)
        return Keyframe(self.position, yaw, quaternion(half_turn @ matrix(self.wrist)))

    def moved(self, delta: Vector) -> Keyframe:
        """The same keyframe translated by ``delta`` (m, world)."""
        x, y, z = (a + float(b) for a, b in zip(self.position, delta, strict=True))
        return Keyframe((x, y, z), self.yaw, self.wrist)

    def turned(self, rotation: NDArray[np.float64], pivot: Vector) -> Keyframe:
        """The keyframe whose tool is turned by ``rotation`` (3, 3, world) about ``pivot``."""
        position, frame = self.frame()
        centre = np.asarray(pivot, dtype=np.float64)
        moved = centre + rotation @ (position - centre)
        return Keyframe.for_frame(moved, rotation @ frame, self.yaw)


@dataclass(frozen=True)
class WristSchedule:
    """The virtual wrist along a trajectory.

    Attributes:
        times: (T,) float64 s, the trajectory's sample times.
        angles: (T,) float64 rad, the wrist's progress (cumulative rotation angle) at each time.
        table_angles: (K,) float64 rad, strictly increasing progress of the waypoints.
        table_quats: (K, 4) float64 wrist quaternions (x, y, z, w) at those waypoints.
    """

    times: NDArray[np.float64]
    angles: NDArray[np.float64]
    table_angles: NDArray[np.float64]
    table_quats: NDArray[np.float64]

    def angle_at(self, t: float) -> float:
        """The wrist progress (rad) at time ``t`` s, clamped to the table."""
        angle = float(np.interp(t, self.times, self.angles))
        return float(np.clip(angle, self.table_angles[0], self.table_angles[-1]))

    def at(self, t: float) -> Quat:
        """The wrist quaternion at time ``t`` s."""
        angle = self.angle_at(t)
        k = int(
            np.clip(np.searchsorted(self.table_angles, angle) - 1, 0, len(self.table_angles) - 2)
        )
        span = self.table_angles[k + 1] - self.table_angles[k]
        fraction = float(np.clip((angle - self.table_angles[k]) / span, 0.0, 1.0))
        q = p.getQuaternionSlerp(
            self.table_quats[k].tolist(), self.table_quats[k + 1].tolist(), fraction
        )
        return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))

    def stopped(self, t: float, velocity: float, acceleration: float, dt: float) -> WristSchedule:
        """A schedule that brakes the wrist from its state at ``t`` with a ruckig stop."""
        angle = self.angle_at(t)
        speed = (
            float(np.interp(t, self.times[:-1], np.diff(self.angles) / np.diff(self.times)))
            if self.times.size > 1
            else 0.0
        )
        stop = stop_motion(
            np.array([angle]),
            np.array([speed]),
            np.zeros(1),
            [velocity],
            [acceleration],
            [100.0 * acceleration],
            (WRIST_JOINT,),
            dt,
        )
        return WristSchedule(stop.times, stop.positions[:, 0], self.table_angles, self.table_quats)


@dataclass(frozen=True)
class PlannedMotion:
    """A timed arm motion with its wrist schedule (None when the wrist stays put)."""

    trajectory: Trajectory
    wrist: WristSchedule | None
    reason: str


@dataclass(frozen=True)
class Limits:
    """Velocity and acceleration limits for one motion: the arm's scaled, and the wrist's.

    Attributes:
        speed: share (0, 1] of the Panda's joint velocity and acceleration limits.
        wrist_velocity: wrist velocity limit, rad/s.
        wrist_acceleration: wrist acceleration limit, rad/s^2.
    """

    speed: float
    wrist_velocity: float
    wrist_acceleration: float


def plan_keyframes(
    arm: PandaArm,
    keyframes: Sequence[Keyframe],
    limits: Limits,
    dt: float,
    checker: CollisionChecker | None = None,
    seed: int = 0,
) -> PlannedMotion | str:
    """Plan the motion through ``keyframes`` from the arm's current configuration.

    Args:
        arm: the arm; ``keyframes[0]`` must be where its hand is now.
        keyframes: at least two keyframes.
        limits: speed share and wrist limits.
        dt: trajectory sampling period, s.
        checker: when given, every IK waypoint must be collision free.
        seed: IK seed.

    Returns:
        The motion, or the reason there is none (unreachable or colliding waypoint).
    """
    qs = [arm.joint_positions()]
    angles, quats = [0.0], [np.asarray(keyframes[0].wrist)]
    for a, b in itertools.pairwise(keyframes):
        count = _substeps(a, b, FINE_STEP_M if limits.speed <= SLOW_SPEED else STEP_M)
        for k in range(1, count + 1):
            pose, wrist = _between(a, b, k / count)
            q = _ik(arm, pose, qs[-1], seed)
            if q is None:
                return f"hand pose unreachable at {_describe(pose)}"
            if checker is not None and not checker.is_free(q):
                return f"arm collides at {_describe(pose)}"
            qs.append(q)
            angles.append(angles[-1] + _angle(quats[-1], wrist))
            quats.append(np.asarray(wrist))
    return _time(arm, np.array(qs), np.array(angles), np.array(quats), limits, dt)


def plan_joint_move(
    arm: PandaArm, q_goal: NDArray[np.float64], speed: float, dt: float
) -> PlannedMotion | str:
    """Plan a straight joint-space move to ``q_goal`` (7,) rad at ``speed`` of the limits."""
    if not arm.within_limits(q_goal):
        return "joint goal outside the limits"
    trajectory = time_parameterize(
        [arm.joint_positions(), q_goal],
        arm.velocity_limits * speed,
        arm.acceleration_limits * speed,
        arm.joint_names,
        dt,
    )
    if trajectory is None:
        return "joint move infeasible under the limits"
    return PlannedMotion(trajectory, None, "joint move")


def _time(
    arm: PandaArm,
    qs: NDArray[np.float64],
    angles: NDArray[np.float64],
    quats: NDArray[np.float64],
    limits: Limits,
    dt: float,
) -> PlannedMotion | str:
    """Time the joints and the wrist progress together (waypoints under 1 mrad apart merged)."""
    path = np.hstack([qs, angles[:, None]])
    keep = [0]
    for k in range(1, len(path)):
        if float(np.max(np.abs(path[k] - path[keep[-1]]))) > 1e-3:
            keep.append(k)
    path, qs, angles, quats = path[keep], qs[keep], angles[keep], quats[keep]
    velocity = np.append(arm.velocity_limits * limits.speed, limits.wrist_velocity)
    acceleration = np.append(arm.acceleration_limits * limits.speed, limits.wrist_acceleration)
    names = (*arm.joint_names, WRIST_JOINT)
    timed = time_parameterize(path, velocity, acceleration, names, dt)
    if timed is None:
        return "keyframe path infeasible under the limits"
    trajectory = Trajectory(
        timed.times,
        timed.positions[:, :7],
        timed.velocities[:, :7],
        timed.accelerations[:, :7],
        arm.joint_names,
    )
    if angles[-1] < 1e-6:
        return PlannedMotion(trajectory, None, f"{len(qs)} IK waypoints")
    turning = np.concatenate([[True], np.diff(angles) > 1e-9])
    schedule = WristSchedule(timed.times, timed.positions[:, 7], angles[turning], quats[turning])
    return PlannedMotion(trajectory, schedule, f"{len(qs)} IK waypoints with the wrist")


def _substeps(a: Keyframe, b: Keyframe, step_m: float) -> int:
    distance = math.dist(a.position, b.position)
    turn = max(abs(b.yaw - a.yaw), _angle(np.asarray(a.wrist), b.wrist))
    return max(1, math.ceil(distance / step_m), math.ceil(turn / STEP_RAD))


def _between(a: Keyframe, b: Keyframe, fraction: float) -> tuple[Pose, Quat]:
    position = np.add(a.position, fraction * np.subtract(b.position, a.position))
    yaw = a.yaw + fraction * (b.yaw - a.yaw)
    q = p.getQuaternionSlerp(list(a.wrist), list(b.wrist), fraction)
    return make_pose(position, top_down(yaw)), (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def _ik(
    arm: PandaArm, pose: Pose, previous: NDArray[np.float64], seed: int
) -> NDArray[np.float64] | None:
    """IK near ``previous``: a solution that jumps more than MAX_IK_JUMP_RAD is refused."""
    for restarts in (0, 6):
        q = solve_ik(
            arm,
            pose,
            seed=seed,
            restarts=restarts,
            q_seed=previous,
            accept=lambda q: float(np.max(np.abs(q - previous))) <= MAX_IK_JUMP_RAD,
        )
        if q is not None:
            return q
    return None


def _angle(a: NDArray[np.float64] | Vector, b: Vector) -> float:
    return rotation_angle(matrix(list(a)).T @ matrix(b))


def _describe(pose: Pose) -> str:
    x, y, z = pose.position
    return f"({x:.3f}, {y:.3f}, {z:.3f}) m"
