from __future__ import annotations

import math

import numpy as np
import pytest

from toolsmith.manipulation.arm import (
    ACCELERATION_LIMITS,
    ARM_JOINT_NAMES,
    JERK_LIMITS,
    VELOCITY_LIMITS,
)
from toolsmith.manipulation.errors import ManipulationError
from toolsmith.manipulation.trajectory import (
    Trajectory,
    online_motion,
    stop_motion,
    time_parameterize,
)

V = np.array(VELOCITY_LIMITS)
A = np.array(ACCELERATION_LIMITS)
J = np.array(JERK_LIMITS)
DT = 1.0 / 240.0
TOL = 1.01


def _path(seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [np.zeros(7)] + [rng.uniform(-1.0, 1.0, 7) for _ in range(3)]


def _jerk(trajectory: Trajectory) -> np.ndarray:
    return np.diff(trajectory.accelerations, axis=0) / np.diff(trajectory.times)[:, None]


def test_trajectory_validates_shapes_and_times() -> None:
    names = ("a", "b")
    good = np.zeros((3, 2))
    with pytest.raises(ValueError, match="positions"):
        Trajectory(np.array([0.0, 0.1, 0.2]), np.zeros((3, 3)), good, good, names)
    with pytest.raises(ValueError, match="increase strictly"):
        Trajectory(np.array([0.0, 0.2, 0.2]), good, good, good, names)
    with pytest.raises(ValueError, match="non-finite"):
        Trajectory(np.array([0.0, 0.1, 0.2]), good, np.full((3, 2), np.nan), good, names)


def test_trajectory_interpolates_linearly_and_clamps() -> None:
    times = np.array([0.0, 1.0, 3.0])
    positions = np.array([[0.0], [1.0], [3.0]])
    traj = Trajectory(times, positions, positions, positions, ("j",))
    assert traj.duration == 3.0
    assert traj.at(0.5)[0][0] == pytest.approx(0.5)
    assert traj.at(2.0)[1][0] == pytest.approx(2.0)
    assert traj.at(-1.0)[0][0] == 0.0 and traj.at(9.0)[2][0] == 3.0
    with pytest.raises(ValueError):
        traj.positions[0, 0] = 5.0


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_time_parameterize_respects_limits(seed: int) -> None:
    path = _path(seed)
    traj = time_parameterize(path, V, A, ARM_JOINT_NAMES, DT)
    assert traj is not None
    assert np.all(np.abs(traj.velocities) <= V * TOL)
    assert np.all(np.abs(traj.accelerations) <= A * TOL)
    np.testing.assert_allclose(traj.positions[0], path[0], atol=1e-9)
    np.testing.assert_allclose(traj.positions[-1], path[-1], atol=1e-9)
    np.testing.assert_allclose(traj.velocities[[0, -1]], 0.0, atol=1e-6)
    assert np.max(np.diff(traj.times)) <= DT + 1e-12
    # Time optimality in one number: some joint runs at a limit somewhere.
    peak = max(np.max(np.abs(traj.velocities) / V), np.max(np.abs(traj.accelerations) / A))
    assert peak > 0.95


def test_time_parameterize_single_waypoint_is_at_rest() -> None:
    traj = time_parameterize([np.ones(7), np.ones(7)], V, A, ARM_JOINT_NAMES, DT)
    assert traj is not None and traj.duration == 0.0


@pytest.mark.parametrize("offset", [1e-6, 8.8e-6, 5e-5])
def test_time_parameterize_a_move_of_microradians_is_at_rest(offset: float) -> None:
    # The arm a few microradians off home (as a sweep left it): TOPP-RA called such a path
    # infeasible and the release reported "arm not home".
    home = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    traj = time_parameterize([home, home + offset], V, A, ARM_JOINT_NAMES, DT)
    assert traj is not None and traj.duration == 0.0
    np.testing.assert_allclose(traj.positions[0], home)


def test_time_parameterize_ends_on_the_last_waypoint_after_dropping_near_ones() -> None:
    path = [np.zeros(7), np.full(7, 0.3), np.full(7, 0.3 + 5e-5)]
    traj = time_parameterize(path, V, A, ARM_JOINT_NAMES, DT)
    assert traj is not None
    np.testing.assert_allclose(traj.positions[-1], path[-1], atol=1e-9)


@pytest.mark.parametrize(
    ("vel", "acc", "match"),
    [
        (np.r_[V[:2], -1.0, V[3:]], A, "velocity limit of joint 'panda_joint3'"),
        (V, np.r_[A[:6], math.nan], "acceleration limit of joint 'panda_joint7'"),
        (V, np.r_[A[:4], math.inf, A[5:]], "acceleration limit of joint 'panda_joint5'"),
        (np.r_[0.0, V[1:]], A, "velocity limit of joint 'panda_joint1'"),
        (V[:6], A, "velocity limits: expected 7 values"),
    ],
)
def test_time_parameterize_rejects_bad_limits(vel: np.ndarray, acc: np.ndarray, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        time_parameterize(_path(0), vel, acc, ARM_JOINT_NAMES, DT)


def test_online_motion_reaches_target_within_jerk_limits() -> None:
    q0, qd0 = np.zeros(7), np.array([1.0, -0.5, 0.3, 0.0, 2.0, -1.0, 0.5])
    target = np.array([0.8, -0.4, 0.6, -1.0, 0.2, 1.5, -0.7])
    traj = online_motion(q0, qd0, np.zeros(7), target, np.zeros(7), V, A, J, ARM_JOINT_NAMES, DT)
    np.testing.assert_allclose(traj.positions[0], q0)
    np.testing.assert_allclose(traj.velocities[0], qd0)
    np.testing.assert_allclose(traj.positions[-1], target, atol=1e-9)
    np.testing.assert_allclose(traj.velocities[-1], 0.0, atol=1e-9)
    assert np.all(np.abs(traj.velocities) <= V * TOL)
    assert np.all(np.abs(traj.accelerations) <= A * TOL)
    assert np.all(np.abs(_jerk(traj)) <= J * TOL)


def test_stop_motion_brings_joints_to_rest() -> None:
    qd0 = 0.9 * V * np.array([1, -1, 1, -1, 1, -1, 1])
    qdd0 = 0.5 * A
    traj = stop_motion(np.zeros(7), qd0, qdd0, V, A, J, ARM_JOINT_NAMES, DT)
    np.testing.assert_allclose(traj.velocities[-1], 0.0, atol=1e-9)
    np.testing.assert_allclose(traj.accelerations[-1], 0.0, atol=1e-9)
    assert np.all(np.abs(traj.velocities) <= V * TOL)
    assert np.all(np.abs(traj.accelerations) <= A * TOL)
    assert np.all(np.abs(_jerk(traj)) <= J * TOL)
    assert traj.duration < 0.5


def test_online_motion_rejects_bad_input() -> None:
    zeros = np.zeros(7)
    with pytest.raises(ValueError, match="jerk limit of joint 'panda_joint2'"):
        stop_motion(zeros, zeros, zeros, V, A, np.r_[J[0], -J[1], J[2:]], ARM_JOINT_NAMES, DT)
    with pytest.raises(ManipulationError, match="qd"):
        stop_motion(zeros, np.full(7, math.nan), zeros, V, A, J, ARM_JOINT_NAMES, DT)
    with pytest.raises(ManipulationError, match="exceeds its maximum velocity"):
        online_motion(zeros, zeros, zeros, np.ones(7), 2 * V, V, A, J, ARM_JOINT_NAMES, DT)
