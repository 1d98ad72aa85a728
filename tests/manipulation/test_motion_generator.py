from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest
from panda_scene import SIM_DT, Scene

from toolsmith.manipulation.kinematics import current_end_effector_pose, pose_error
from toolsmith.manipulation.motion_generator import MotionGenerator, MotionPlan, concatenate
from toolsmith.manipulation.trajectory import time_parameterize
from toolsmith.worlds.pose import Pose

DOWN = p.getQuaternionFromEuler((math.pi, 0.0, 0.0))


def test_to_pose_plans_a_free_timed_motion(scene: Scene) -> None:
    wall = scene.add_box((0.12, 0.02, 0.15), (0.45, 0.0, 0.15))
    motion = MotionGenerator(scene.client_id, scene.arm, [scene.plane_id, wall], seed=0, dt=SIM_DT)
    start = motion.to_pose(Pose((0.45, 0.3, 0.12), DOWN))
    assert start.trajectory is not None
    scene.arm.set_joint_positions(start.trajectory.positions[-1])
    plan = motion.to_pose(Pose((0.45, -0.3, 0.12), DOWN))
    assert plan.ok and plan.trajectory is not None, plan.reason
    assert motion.checker().configurations_are_free(plan.trajectory.positions)
    assert np.all(np.abs(plan.trajectory.velocities) <= scene.arm.velocity_limits * 1.01)


def test_unreachable_pose_and_blocked_line_give_reasons(scene: Scene) -> None:
    box = scene.add_box((0.05, 0.05, 0.05), (0.307, 0.0, 0.3))
    motion = MotionGenerator(scene.client_id, scene.arm, [scene.plane_id, box], dt=SIM_DT)
    far = motion.to_pose(Pose((1.5, 0.0, 0.3), DOWN))
    assert not far.ok and "no collision-free IK" in far.reason
    blocked = motion.linear(Pose((0.307, 0.0, 0.2), DOWN))
    assert not blocked.ok and "collides" in blocked.reason
    clear = motion.linear(Pose((0.307, 0.0, 0.2), DOWN), ignore=[box])
    assert clear.trajectory is not None
    scene.arm.set_joint_positions(clear.trajectory.positions[-1])
    reached = current_end_effector_pose(scene.arm)
    assert pose_error(reached, Pose((0.307, 0.0, 0.2), DOWN))[0] < 0.005


def test_concatenate_joins_in_time(scene: Scene) -> None:
    arm = scene.arm
    a = time_parameterize(
        [arm.home, arm.home + 0.2],
        arm.velocity_limits,
        arm.acceleration_limits,
        arm.joint_names,
        SIM_DT,
    )
    b = time_parameterize(
        [arm.home + 0.2, arm.home],
        arm.velocity_limits,
        arm.acceleration_limits,
        arm.joint_names,
        SIM_DT,
    )
    assert a is not None and b is not None
    joined = concatenate([a, b])
    assert joined.duration == pytest.approx(a.duration + b.duration)
    assert joined.times.size == a.times.size + b.times.size - 1
    np.testing.assert_allclose(joined.positions[-1], arm.home, atol=1e-12)
    with pytest.raises(ValueError, match="reason"):
        MotionPlan(None, "")
