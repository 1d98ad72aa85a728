from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest
from panda_scene import Scene

from toolsmith.manipulation.kinematics import (
    ORIENTATION_TOLERANCE_RAD,
    POSITION_TOLERANCE_M,
    JointStateSaver,
    WorldSaver,
    forward_kinematics,
    pose_error,
    solve_ik,
)
from toolsmith.worlds.pose import Pose

DOWN = p.getQuaternionFromEuler((math.pi, 0.0, 0.0))

REACHABLE = [
    Pose((0.5, 0.0, 0.3), DOWN),
    Pose((0.4, 0.3, 0.1), p.getQuaternionFromEuler((math.pi, 0.0, 0.7))),
    Pose((0.6, -0.2, 0.05), DOWN),
    Pose((0.3, 0.0, 0.6), p.getQuaternionFromEuler((math.pi / 2, 0.0, 0.0))),
    Pose((-0.3, 0.4, 0.3), DOWN),
]


@pytest.mark.parametrize("target", REACHABLE)
def test_ik_reaches_reachable_poses(scene: Scene, target: Pose) -> None:
    before = scene.arm.joint_positions()
    q = solve_ik(scene.arm, target, seed=0)
    assert q is not None
    assert scene.arm.within_limits(q)
    position_error, angle_error = pose_error(forward_kinematics(scene.arm, q), target)
    assert position_error < POSITION_TOLERANCE_M
    assert angle_error < ORIENTATION_TOLERANCE_RAD
    np.testing.assert_array_equal(scene.arm.joint_positions(), before)


@pytest.mark.parametrize(
    "target",
    [Pose((1.5, 0.0, 0.3), DOWN), Pose((0.0, 0.0, 1.4), DOWN), Pose((0.0, 0.0, -0.5), DOWN)],
)
def test_ik_returns_none_for_unreachable_poses(scene: Scene, target: Pose) -> None:
    assert solve_ik(scene.arm, target, seed=0, restarts=3) is None


def test_ik_is_deterministic_and_honours_accept(scene: Scene) -> None:
    target = REACHABLE[1]
    first = solve_ik(scene.arm, target, seed=3)
    second = solve_ik(scene.arm, target, seed=3)
    assert first is not None and second is not None
    np.testing.assert_array_equal(first, second)
    assert solve_ik(scene.arm, target, seed=3, restarts=2, accept=lambda q: False) is None


def test_forward_kinematics_of_home(scene: Scene) -> None:
    pose = forward_kinematics(scene.arm, scene.arm.home)
    assert pose.position == pytest.approx((0.307, 0.0, 0.485), abs=2e-3)
    assert pose_error(pose, Pose(pose.position, DOWN))[1] < 1e-2


def test_savers_restore_joints_and_bodies(scene: Scene) -> None:
    cid = scene.client_id
    box = scene.add_box((0.02, 0.02, 0.02), (0.5, 0.0, 0.3), mass=0.1)
    start_box = p.getBasePositionAndOrientation(box, physicsClientId=cid)
    q0 = scene.arm.joint_positions()
    with JointStateSaver(cid, scene.arm.body_id, [box]):
        scene.arm.set_joint_positions(q0 + 0.3)
        p.resetBasePositionAndOrientation(box, (1.0, 1.0, 1.0), (0, 0, 0, 1), physicsClientId=cid)
    np.testing.assert_allclose(scene.arm.joint_positions(), q0)
    assert p.getBasePositionAndOrientation(box, physicsClientId=cid) == start_box
    with WorldSaver(cid):
        scene.arm.set_joint_positions(q0 - 0.2)
        for _ in range(50):
            p.stepSimulation(physicsClientId=cid)
    np.testing.assert_allclose(scene.arm.joint_positions(), q0)
    assert p.getBasePositionAndOrientation(box, physicsClientId=cid)[0] == start_box[0]
