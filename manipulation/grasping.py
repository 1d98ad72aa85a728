"""Top-down pick-and-place primitives on a known body: approach, grasp, lift, place, retreat."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from toolsmith.manipulation.arm import PandaArm
from toolsmith.manipulation.collision import Attachment
from toolsmith.manipulation.execution import ExecutionResult, TrajectoryExecutor
from toolsmith.manipulation.kinematics import current_end_effector_pose
from toolsmith.manipulation.motion_generator import MotionGenerator, MotionPlan
from toolsmith.worlds.pose import Pose


@dataclass(frozen=True)
class TopDownGrasp:
    """A grasp with the gripper pointing straight down.

    Attributes:
        position: world position of the point between the fingertips (panda_grasptarget), m.
        yaw: rotation of the gripper about the world z axis, rad. At yaw 0 the fingers close
            along the world y axis; in general along (-sin yaw, cos yaw, 0).
    """

    position: tuple[float, float, float]
    yaw: float = 0.0

    def __post_init__(self) -> None:
        """Check the position length and finiteness."""
        values = (*self.position, self.yaw)
        if len(self.position) != 3 or not all(math.isfinite(v) for v in values):
            raise ValueError(f"TopDownGrasp: expected finite (x, y, z) and yaw, got {values}")

    def pose(self, dz: float = 0.0) -> Pose:
        """End-effector pose of the grasp, raised by ``dz`` metres."""
        x, y, z = self.position
        quaternion = p.getQuaternionFromEuler((math.pi, 0.0, self.yaw))
        return Pose((x, y, z + dz), tuple(quaternion))


@dataclass(frozen=True)
class GraspConfig:
    """Settings of the primitives.

    Attributes:
        approach_height_m: pre-grasp and pre-place height above the grasp point, m.
        lift_height_m: default lift and retreat height, m.
        grip_force_n: closing force per finger, N.
        min_finger_force_n: normal force each finger must feel for a grasp to count, N.
        close_time_s: simulated time given to closing or opening the fingers, s.
        lift_ratio: share of the lift height the body must rise to count as carried.
    """

    approach_height_m: float = 0.10
    lift_height_m: float = 0.10
    grip_force_n: float = 20.0
    min_finger_force_n: float = 1.0
    close_time_s: float = 0.5
    lift_ratio: float = 0.8

    def __post_init__(self) -> None:
        """Check that every setting is positive."""
        for name in self.__dataclass_fields__:
            if not getattr(self, name) > 0.0:
                raise ValueError(f"GraspConfig.{name} must be > 0, got {getattr(self, name)}")


@dataclass(frozen=True)
class GraspResult:
    """Outcome of a primitive.

    Attributes:
        success: whether the primitive achieved its goal.
        reason: what happened, for people and logs.
        finger_forces_n: summed normal contact force on the (left, right) finger, N.
        execution: the last trajectory execution, if one ran.
    """

    success: bool
    reason: str
    finger_forces_n: tuple[float, float] = (0.0, 0.0)
    execution: ExecutionResult | None = None

    def __post_init__(self) -> None:
        """Require a reason."""
        if not self.reason:
            raise ValueError("GraspResult.reason must not be empty")


class Grasper:
    """Blocking top-down pick-and-place primitives; bodies are passed in by id.

    For cancellable use, plan with :class:`MotionGenerator` and poll the executor directly.
    """

    def __init__(
        self,
        arm: PandaArm,
        executor: TrajectoryExecutor,
        motion: MotionGenerator,
        config: GraspConfig | None = None,
    ) -> None:
        """Combine an arm, the executor that drives it and the motion generator that plans."""
        self.arm = arm
        self.executor = executor
        self.motion = motion
        self.config = config or GraspConfig()

    def approach(self, grasp: TopDownGrasp) -> GraspResult:
        """Open the gripper and move collision-free to ``approach_height_m`` above the grasp."""
        self.arm.open()
        plan = self.motion.to_pose(grasp.pose(self.config.approach_height_m))
        return self._execute(plan, "approached")

    def grasp(self, body_id: int, grasp: TopDownGrasp) -> GraspResult:
        """Descend onto ``body_id`` in a straight line, close, and check both fingers' forces."""
        descend = self.motion.linear(grasp.pose(), ignore=[body_id])
        moved = self._execute(descend, "descended")
        if not moved.success:
            return moved
        self.arm.close(self.config.grip_force_n)
        self._wait(self.config.close_time_s)
        forces = self.finger_forces(body_id)
        weakest = min(forces)
        if weakest < self.config.min_finger_force_n:
            side = "left" if forces[0] <= forces[1] else "right"
            return GraspResult(
                False,
                f"no grip: {side} finger feels {weakest:.2f} N "
                f"(< {self.config.min_finger_force_n} N)",
                forces,
                moved.execution,
            )
        return GraspResult(True, f"grasped with {forces[0]:.1f} N / {forces[1]:.1f} N", forces)

    def lift(self, body_id: int, height_m: float | None = None) -> GraspResult:
        """Raise the gripper straight up and check that ``body_id`` came along."""
        height = self.config.lift_height_m if height_m is None else height_m
        z_before = _base_z(self.arm.client_id, body_id)
        plan = self.motion.linear(
            _raised(current_end_effector_pose(self.arm), height), ignore=[body_id]
        )
        moved = self._execute(plan, "lifted")
        if not moved.success:
            return moved
        risen = _base_z(self.arm.client_id, body_id) - z_before
        forces = self.finger_forces(body_id)
        if risen < self.config.lift_ratio * height or min(forces) <= 0.0:
            return GraspResult(
                False,
                f"body rose {risen * 100:.1f} cm of {height * 100:.1f} cm: dropped",
                forces,
                moved.execution,
            )
        return GraspResult(True, f"lifted the body {risen * 100:.1f} cm", forces, moved.execution)

    def place(self, body_id: int, release: TopDownGrasp) -> GraspResult:
        """Carry ``body_id`` above ``release``, lower it there and open the gripper."""
        attachment = Attachment.from_current(self.arm, body_id)
        above = release.pose(self.config.approach_height_m)
        moved = self._execute(self.motion.to_pose(above, attached=[attachment]), "carried")
        if not moved.success:
            return moved
        moved = self._execute(self.motion.linear(release.pose(), ignore=[body_id]), "lowered")
        if not moved.success:
            return moved
        self.arm.open()
        self._wait(self.config.close_time_s)
        if max(self.finger_forces(body_id)) > 0.0:
            return GraspResult(False, "the body still touches a finger after opening")
        return GraspResult(True, "placed and released", execution=moved.execution)

    def retreat(self, height_m: float | None = None, ignore: tuple[int, ...] = ()) -> GraspResult:
        """Move the gripper straight up by ``height_m`` (default ``lift_height_m``)."""
        height = self.config.lift_height_m if height_m is None else height_m
        target = _raised(current_end_effector_pose(self.arm), height)
        return self._execute(self.motion.linear(target, ignore=ignore), "retreated")

    def finger_forces(self, body_id: int) -> tuple[float, float]:
        """Summed normal contact force (N) between each finger and ``body_id``."""
        cid, robot = self.arm.client_id, self.arm.body_id
        sums = []
        for finger in self.arm.finger_indices:
            contacts = p.getContactPoints(robot, body_id, linkIndexA=finger, physicsClientId=cid)
            sums.append(float(sum(c[9] for c in contacts)))
        return sums[0], sums[1]

    def _execute(self, plan: MotionPlan, verb: str) -> GraspResult:
        if plan.trajectory is None:
            return GraspResult(False, plan.reason)
        result = self.executor.run(plan.trajectory)
        if not result.succeeded:
            return GraspResult(False, f"{plan.reason}: {result.message}", execution=result)
        return GraspResult(True, f"{verb}: {plan.reason}", execution=result)

    def _wait(self, seconds: float) -> None:
        """Step the simulation; the executor's last command keeps the arm where it stopped."""
        for _ in range(int(np.ceil(seconds / self.executor.sim_dt))):
            p.stepSimulation(physicsClientId=self.arm.client_id)


def _raised(pose: Pose, height: float) -> Pose:
    x, y, z = pose.position
    return Pose((x, y, z + height), pose.quaternion)


def _base_z(client_id: int, body_id: int) -> float:
    return float(p.getBasePositionAndOrientation(body_id, physicsClientId=client_id)[0][2])
