"""Collision-checked, time-parameterised arm motions to configurations, poses and along lines."""

from __future__ import annotations

import itertools
import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from toolsmith.manipulation.arm import PandaArm
from toolsmith.manipulation.collision import DEFAULT_STEP_RAD, Attachment, CollisionChecker
from toolsmith.manipulation.kinematics import current_end_effector_pose, solve_ik
from toolsmith.manipulation.motion_planning import PlannerConfig, plan_joint_path
from toolsmith.manipulation.trajectory import Trajectory, time_parameterize
from toolsmith.worlds.pose import Pose

logger = logging.getLogger(__name__)

LINE_STEP_M = 0.01
"""Cartesian spacing of the IK waypoints of a straight-line move, m."""

MAX_IK_JUMP_RAD = 0.25
"""Largest joint change allowed between consecutive waypoints of a straight-line move, rad."""


@dataclass(frozen=True)
class MotionPlan:
    """A planned arm motion, or the reason there is none.

    Attributes:
        trajectory: the time-parameterised motion, or None when planning failed.
        reason: what was planned, or why it failed.
    """

    trajectory: Trajectory | None
    reason: str

    def __post_init__(self) -> None:
        """Require a reason."""
        if not self.reason:
            raise ValueError("MotionPlan.reason must not be empty")

    @property
    def ok(self) -> bool:
        """Whether a trajectory was found."""
        return self.trajectory is not None


class MotionGenerator:
    """Plans arm motions from the current configuration: IK, collision-free path, TOPP-RA timing.

    Every returned trajectory is checked sample by sample against the obstacles.
    """

    def __init__(
        self,
        client_id: int,
        arm: PandaArm,
        obstacles: Sequence[int],
        seed: int = 0,
        dt: float = 1.0 / 240.0,
        margin_m: float = 0.005,
        planner_config: PlannerConfig | None = None,
    ) -> None:
        """Store the scene description used by every plan.

        Args:
            client_id: PyBullet physics client id.
            arm: the arm.
            obstacles: body ids to avoid (per call, some may be ignored or attached).
            seed: seed of IK restarts and RRT-Connect.
            dt: trajectory sampling period, s (the simulation step).
            margin_m: clearance from obstacles, m.
            planner_config: RRT-Connect settings.
        """
        self.client_id = client_id
        self.arm = arm
        self.obstacles = tuple(obstacles)
        self.seed = seed
        self.dt = dt
        self.margin_m = margin_m
        self.planner_config = planner_config or PlannerConfig()

    def checker(
        self, ignore: Sequence[int] = (), attached: Sequence[Attachment] = ()
    ) -> CollisionChecker:
        """Return a checker for the obstacles minus ``ignore`` and the attached bodies."""
        skip = set(ignore) | {a.body_id for a in attached}
        obstacles = [b for b in self.obstacles if b not in skip]
        return CollisionChecker(self.client_id, self.arm, obstacles, attached, self.margin_m)

    def to_configuration(
        self,
        q_goal: NDArray[np.float64],
        ignore: Sequence[int] = (),
        attached: Sequence[Attachment] = (),
    ) -> MotionPlan:
        """Plan a collision-free motion from the current configuration to ``q_goal`` (7,) rad."""
        checker = self.checker(ignore, attached)
        path = plan_joint_path(
            checker, self.arm.joint_positions(), q_goal, self.seed, self.planner_config
        )
        if path is None:
            return MotionPlan(None, "no collision-free joint path to the goal configuration")
        return self._time(path, checker, f"joint path with {len(path)} waypoints")

    def to_pose(
        self, pose: Pose, ignore: Sequence[int] = (), attached: Sequence[Attachment] = ()
    ) -> MotionPlan:
        """Plan a collision-free motion that brings the end effector to ``pose``."""
        checker = self.checker(ignore, attached)
        q_goal = solve_ik(self.arm, pose, seed=self.seed, accept=checker.is_free)
        if q_goal is None:
            return MotionPlan(None, f"no collision-free IK solution for {_describe(pose)}")
        return self.to_configuration(q_goal, ignore, attached)

    def linear(
        self, pose: Pose, ignore: Sequence[int] = (), attached: Sequence[Attachment] = ()
    ) -> MotionPlan:
        """Plan a straight-line end-effector motion from its current pose to ``pose``."""
        checker = self.checker(ignore, attached)
        start = current_end_effector_pose(self.arm)
        distance = float(np.linalg.norm(np.subtract(pose.position, start.position)))
        count = max(1, int(np.ceil(distance / LINE_STEP_M)))
        path = [self.arm.joint_positions()]
        for k in range(1, count + 1):
            waypoint = _interpolate_pose(start, pose, k / count)
            q = solve_ik(self.arm, waypoint, seed=self.seed, restarts=0, q_seed=path[-1])
            if q is None:
                return MotionPlan(None, f"line unreachable at {_describe(waypoint)}")
            if np.max(np.abs(q - path[-1])) > MAX_IK_JUMP_RAD:
                return MotionPlan(None, f"IK jumps configuration at {_describe(waypoint)}")
            if not checker.path_is_free(path[-1], q):
                return MotionPlan(None, f"line collides near {_describe(waypoint)}")
            path.append(q)
        return self._time(path, checker, f"straight line to {_describe(pose)}")

    def _time(
        self, path: list[NDArray[np.float64]], checker: CollisionChecker, what: str
    ) -> MotionPlan:
        """Time-parameterise ``path``; stop at every waypoint if the smooth spline collides."""
        arm = self.arm
        trajectory = time_parameterize(
            path, arm.velocity_limits, arm.acceleration_limits, arm.joint_names, self.dt
        )
        if trajectory is None:
            return MotionPlan(None, f"{what}: infeasible under the joint limits")
        if checker.configurations_are_free(_spaced(trajectory.positions)):
            return MotionPlan(trajectory, what)
        logger.info("%s: spline leaves the checked segments; stopping at each waypoint", what)
        pieces = [
            time_parameterize(
                [a, b], arm.velocity_limits, arm.acceleration_limits, arm.joint_names, self.dt
            )
            for a, b in itertools.pairwise(path)
        ]
        if any(piece is None for piece in pieces):
            return MotionPlan(None, f"{what}: infeasible under the joint limits")
        return MotionPlan(concatenate([t for t in pieces if t is not None]), what)


def concatenate(trajectories: Sequence[Trajectory]) -> Trajectory:
    """Join trajectories end to start (each must start where the previous one ends).

    Raises:
        ValueError: when the list is empty or the joint names differ.
    """
    if not trajectories:
        raise ValueError("concatenate: no trajectories")
    names = trajectories[0].joint_names
    if any(t.joint_names != names for t in trajectories):
        raise ValueError("concatenate: joint names differ")
    offsets = np.concatenate([[0.0], np.cumsum([t.duration for t in trajectories])])
    first = [0] + [1] * (len(trajectories) - 1)
    parts = list(zip(trajectories, first, offsets, strict=False))
    return Trajectory(
        np.concatenate([t.times[k:] + offset for t, k, offset in parts]),
        np.concatenate([t.positions[k:] for t, k, _ in parts]),
        np.concatenate([t.velocities[k:] for t, k, _ in parts]),
        np.concatenate([t.accelerations[k:] for t, k, _ in parts]),
        names,
    )


def _spaced(positions: NDArray[np.float64], step: float = DEFAULT_STEP_RAD) -> NDArray[np.float64]:
    """Samples about ``step`` apart in the largest joint change (first and last kept)."""
    kept = [0]
    for k in range(1, positions.shape[0]):
        if np.max(np.abs(positions[k] - positions[kept[-1]])) >= 0.9 * step:
            kept.append(k)
    if kept[-1] != positions.shape[0] - 1:
        kept.append(positions.shape[0] - 1)
    return positions[kept]


def _interpolate_pose(a: Pose, b: Pose, fraction: float) -> Pose:
    position = np.add(a.position, fraction * np.subtract(b.position, a.position))
    quaternion = p.getQuaternionSlerp(a.quaternion, b.quaternion, fraction)
    return Pose(
        (float(position[0]), float(position[1]), float(position[2])),
        (float(quaternion[0]), float(quaternion[1]), float(quaternion[2]), float(quaternion[3])),
    )


def _describe(pose: Pose) -> str:
    x, y, z = pose.position
    return f"({x:.3f}, {y:.3f}, {z:.3f}) m"
