from __future__ import annotations

import numpy as np
import pytest
from panda_scene import SIM_DT, Scene

from toolsmith.manipulation.errors import ManipulationError
from toolsmith.manipulation.execution import ExecutionResult, ExecutionStatus, TrajectoryExecutor
from toolsmith.manipulation.trajectory import Trajectory, time_parameterize

# 0.01 rad at the shoulder moves the hand about 1 cm at the Panda's reach of 0.85 m; above that
# a collision-checked path with a 5 mm margin could no longer be trusted in execution.
TRACKING_BOUND_RAD = 0.01
GOAL = np.array([0.8, 0.5, -0.6, 0.7, 0.9, -0.8, 1.0])


def _trajectory(scene: Scene, goal: np.ndarray) -> Trajectory:
    arm = scene.arm
    mid = (arm.joint_positions() + goal) / 2 + 0.2
    traj = time_parameterize(
        [arm.joint_positions(), mid, goal],
        arm.velocity_limits,
        arm.acceleration_limits,
        arm.joint_names,
        SIM_DT,
    )
    assert traj is not None
    return traj


def test_tracking_error_is_bounded_and_goal_reached(scene: Scene) -> None:
    arm = scene.arm
    goal = arm.home + GOAL
    executor = TrajectoryExecutor(scene.client_id, arm, SIM_DT)
    result = executor.run(_trajectory(scene, goal))
    assert result.status is ExecutionStatus.SUCCEEDED, result.message
    assert result.max_tracking_error_rad is not None
    assert result.max_tracking_error_rad < TRACKING_BOUND_RAD
    assert np.max(np.abs(arm.joint_positions() - goal)) < 0.01


def test_polling_and_measured_speeds_stay_within_limits(scene: Scene) -> None:
    arm = scene.arm
    executor = TrajectoryExecutor(scene.client_id, arm, SIM_DT)
    traj = _trajectory(scene, arm.home + GOAL)
    executor.start(traj)
    assert executor.active and executor.result is None
    steps, peak = 0, 0.0
    while not executor.step():
        steps += 1
        peak = max(peak, float(np.max(np.abs(arm.joint_velocities()) / arm.velocity_limits)))
    assert steps >= int(traj.duration / SIM_DT) - 1
    assert peak <= 1.02
    assert executor.result is not None and executor.result.succeeded


def test_cancel_stops_smoothly(scene: Scene) -> None:
    arm = scene.arm
    executor = TrajectoryExecutor(scene.client_id, arm, SIM_DT)
    traj = _trajectory(scene, arm.home + GOAL)
    executor.start(traj)
    for _ in range(int(0.5 * traj.duration / SIM_DT)):
        assert not executor.step()
    assert np.max(np.abs(arm.joint_velocities())) > 0.5
    executor.cancel()
    stop = executor.trajectory
    assert stop is not None and stop is not traj
    jerk = np.diff(stop.accelerations, axis=0) / np.diff(stop.times)[:, None]
    assert np.all(np.abs(jerk) <= arm.jerk_limits * 1.01)
    assert np.all(np.abs(stop.accelerations) <= arm.acceleration_limits * 1.01)
    peak = 0.0
    previous = arm.joint_velocities()
    peak_acc = 0.0
    while not executor.step():
        velocity = arm.joint_velocities()
        peak = max(peak, float(np.max(np.abs(velocity) / arm.velocity_limits)))
        acc = np.abs(velocity - previous) / SIM_DT
        peak_acc = max(peak_acc, float(np.max(acc / arm.acceleration_limits)))
        previous = velocity
    result = executor.result
    assert result is not None and result.status is ExecutionStatus.CANCELLED, result
    assert np.max(np.abs(arm.joint_velocities())) < 0.01
    assert peak <= 1.02
    assert peak_acc <= 1.1
    assert result.max_tracking_error_rad is not None
    assert result.max_tracking_error_rad < TRACKING_BOUND_RAD
    assert result.duration_s < traj.duration


def test_far_start_fails_and_wrong_joints_raise(scene: Scene) -> None:
    arm = scene.arm
    executor = TrajectoryExecutor(scene.client_id, arm, SIM_DT)
    traj = _trajectory(scene, arm.home + GOAL)
    arm.set_joint_positions(arm.home + 0.3)
    result = executor.run(traj)
    assert result.status is ExecutionStatus.FAILED and "starts" in result.message
    renamed = Trajectory(
        traj.times, traj.positions, traj.velocities, traj.accelerations, tuple("abcdefg")
    )
    with pytest.raises(ManipulationError, match="joints"):
        executor.start(renamed)


def test_execution_result_is_validated() -> None:
    with pytest.raises(ValueError, match="status"):
        ExecutionResult("succeeded", "ok")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=">= 0"):
        ExecutionResult(ExecutionStatus.FAILED, "x", duration_s=-1.0)
