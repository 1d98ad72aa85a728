"""Running a ``Trajectory`` on the simulated arm with position control, one physics step a call."""

from __future__ import annotations

import enum
import logging
import math
from dataclasses import dataclass

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from toolsmith.manipulation.arm import PandaArm
from toolsmith.manipulation.errors import ManipulationError
from toolsmith.manipulation.trajectory import Trajectory, stop_motion

logger = logging.getLogger(__name__)

POSITION_GAIN = 0.3
"""PyBullet position-control gain (share of the position error corrected per step)."""

VELOCITY_GAIN = 1.0
"""PyBullet position-control velocity gain."""

START_TOLERANCE_RAD = 0.05
"""A trajectory may start at most this far (any joint) from the measured configuration."""


class ExecutionStatus(enum.Enum):
    """How a trajectory execution ended."""

    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELLED = "cancelled"


@dataclass(frozen=True)
class ExecutionResult:
    """Outcome of executing a trajectory.

    Attributes:
        status: how it ended.
        message: a human-readable reason.
        max_tracking_error_rad: largest |q_measured - q_desired| over joints and steps, rad.
        duration_s: simulated time spent, s.
    """

    status: ExecutionStatus
    message: str
    max_tracking_error_rad: float | None = None
    duration_s: float = 0.0

    def __post_init__(self) -> None:
        """Check the status type and that the numbers are non-negative."""
        if not isinstance(self.status, ExecutionStatus):
            raise ValueError(
                f"ExecutionResult.status: expected ExecutionStatus, got {self.status!r}"
            )
        if self.duration_s < 0.0 or (self.max_tracking_error_rad or 0.0) < 0.0:
            raise ValueError("ExecutionResult: duration and tracking error must be >= 0")

    @property
    def succeeded(self) -> bool:
        """Whether the status is SUCCEEDED."""
        return self.status is ExecutionStatus.SUCCEEDED


class TrajectoryExecutor:
    """Tracks trajectories with PyBullet position control, stepping the simulation itself.

    Polling use: ``start(trajectory)`` then ``step()`` until it returns True, then ``result``.
    ``cancel()`` replaces the rest of the motion with a ruckig stop from the measured state.
    After the trajectory's end the executor keeps commanding the final configuration until the
    arm settles within ``goal_tolerance_rad`` and below ``rest_speed_rad_s`` (or
    ``settle_timeout_s`` passes, which fails the execution).
    """

    def __init__(
        self,
        client_id: int,
        arm: PandaArm,
        sim_dt: float = 1.0 / 240.0,
        goal_tolerance_rad: float = 0.01,
        rest_speed_rad_s: float = 0.01,
        settle_timeout_s: float = 1.0,
    ) -> None:
        """Set up an idle executor.

        Args:
            client_id: PyBullet physics client id.
            arm: the arm to drive.
            sim_dt: the simulation time step the world uses, s.
            goal_tolerance_rad: largest final joint error accepted, rad.
            rest_speed_rad_s: largest final joint speed accepted, rad/s.
            settle_timeout_s: longest time allowed for settling after the trajectory ends, s.

        Raises:
            ValueError: on a non-positive time step or tolerance.
        """
        for name, value in (
            ("sim_dt", sim_dt),
            ("goal_tolerance_rad", goal_tolerance_rad),
            ("rest_speed_rad_s", rest_speed_rad_s),
        ):
            if not value > 0.0:
                raise ValueError(f"{name} must be > 0, got {value}")
        self.client_id = client_id
        self.arm = arm
        self.sim_dt = sim_dt
        self.goal_tolerance_rad = goal_tolerance_rad
        self.rest_speed_rad_s = rest_speed_rad_s
        self.settle_timeout_s = settle_timeout_s
        self._trajectory: Trajectory | None = None
        self._t = 0.0
        self._elapsed = 0.0
        self._max_error = 0.0
        self._cancelled = False
        self._result: ExecutionResult | None = None

    @property
    def result(self) -> ExecutionResult | None:
        """The outcome of the last execution once it is done, else None."""
        return self._result

    @property
    def trajectory(self) -> Trajectory | None:
        """The trajectory being tracked: the started one, or the stop motion after ``cancel``."""
        return self._trajectory

    @property
    def active(self) -> bool:
        """Whether a trajectory is being executed."""
        return self._trajectory is not None and self._result is None

    def start(self, trajectory: Trajectory) -> None:
        """Begin executing ``trajectory``; a start far from the measured state fails at once.

        Raises:
            ManipulationError: when the trajectory's joints are not the arm's.
        """
        if trajectory.joint_names != self.arm.joint_names:
            raise ManipulationError(
                f"trajectory joints {trajectory.joint_names} are not the arm's "
                f"{self.arm.joint_names}"
            )
        self._trajectory, self._t, self._elapsed = trajectory, 0.0, 0.0
        self._max_error, self._cancelled, self._result = 0.0, False, None
        offset = float(np.max(np.abs(trajectory.positions[0] - self.arm.joint_positions())))
        if offset > START_TOLERANCE_RAD:
            self._finish(ExecutionStatus.FAILED, f"trajectory starts {offset:.3f} rad away")

    def step(self) -> bool:
        """Advance the simulation by one step; return True when the execution is done."""
        if self._trajectory is None or self._result is not None:
            return True
        trajectory = self._trajectory
        q_now, _, _ = trajectory.at(self._t)
        self._t += self.sim_dt
        self._elapsed += self.sim_dt
        q_des, _, _ = trajectory.at(self._t)
        # PyBullet's position motor drives the joint at about vT + kp (qT - q) / dt during the
        # step, so the target is the desired position at the step's start and the target
        # velocity the mean desired velocity over the step: no one-step lead or lag.
        self._command(q_now, (q_des - q_now) / self.sim_dt)
        p.stepSimulation(physicsClientId=self.client_id)
        error = float(np.max(np.abs(self.arm.joint_positions() - q_des)))
        if self._t <= trajectory.duration + 1e-9:
            self._max_error = max(self._max_error, error)
            return False
        return self._check_settled(error, trajectory.duration)

    def _check_settled(self, error: float, duration: float) -> bool:
        speed = float(np.max(np.abs(self.arm.joint_velocities())))
        status = ExecutionStatus.CANCELLED if self._cancelled else ExecutionStatus.SUCCEEDED
        if error <= self.goal_tolerance_rad and speed <= self.rest_speed_rad_s:
            verb = "stopped" if self._cancelled else "reached the goal"
            self._finish(status, f"{verb}: final error {error:.4f} rad, speed {speed:.4f} rad/s")
            return True
        if self._t > duration + self.settle_timeout_s:
            self._finish(
                ExecutionStatus.FAILED,
                f"did not settle: error {error:.4f} rad, speed {speed:.4f} rad/s",
            )
            return True
        return False

    def cancel(self) -> None:
        """Stop smoothly: switch to a jerk-limited stop from the measured state (no-op if idle)."""
        if not self.active or self._cancelled:
            return
        assert self._trajectory is not None
        arm = self.arm
        _, _, qdd_des = self._trajectory.at(self._t)
        acc = np.clip(qdd_des, -arm.acceleration_limits, arm.acceleration_limits)
        stop = stop_motion(
            arm.joint_positions(),
            arm.joint_velocities(),
            acc,
            arm.velocity_limits,
            arm.acceleration_limits,
            arm.jerk_limits,
            arm.joint_names,
            self.sim_dt,
        )
        self._trajectory, self._t, self._cancelled = stop, 0.0, True

    def run(self, trajectory: Trajectory, max_time_s: float = math.inf) -> ExecutionResult:
        """Execute ``trajectory`` to the end (blocking) and return the result.

        Args:
            trajectory: the motion.
            max_time_s: cancel (smoothly) after this much simulated time.
        """
        self.start(trajectory)
        while not self.step():
            if self._elapsed >= max_time_s:
                self.cancel()
        assert self._result is not None
        return self._result

    def _command(self, q: NDArray[np.float64], qd: NDArray[np.float64]) -> None:
        p.setJointMotorControlArray(
            self.arm.body_id,
            self.arm.joint_indices,
            p.POSITION_CONTROL,
            targetPositions=q.tolist(),
            targetVelocities=qd.tolist(),
            forces=self.arm.max_forces.tolist(),
            positionGains=[POSITION_GAIN] * self.arm.dof,
            velocityGains=[VELOCITY_GAIN] * self.arm.dof,
            physicsClientId=self.client_id,
        )

    def _finish(self, status: ExecutionStatus, message: str) -> None:
        self._result = ExecutionResult(status, message, self._max_error, self._elapsed)
        logger.debug("execution %s: %s", status.value, message)
