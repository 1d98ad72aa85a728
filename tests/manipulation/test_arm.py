from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from panda_scene import SIM_DT, Scene

from toolsmith.manipulation.arm import ACCELERATION_LIMITS, JERK_LIMITS, PandaArm
from toolsmith.manipulation.errors import ManipulationError


def test_reads_joints_links_and_limits(scene: Scene) -> None:
    arm = scene.arm
    assert arm.joint_indices == (0, 1, 2, 3, 4, 5, 6)
    assert arm.joint_names[0] == "panda_joint1"
    info = p.getJointInfo(arm.body_id, arm.ee_link, physicsClientId=scene.client_id)
    assert info[12].decode() == "panda_grasptarget"
    assert arm.upper_limits[3] == pytest.approx(0.0)
    assert arm.lower_limits[5] == pytest.approx(-0.0873)
    np.testing.assert_allclose(arm.velocity_limits, [2.175] * 4 + [2.61] * 3)
    np.testing.assert_allclose(arm.max_forces, [87.0] * 4 + [12.0] * 3)
    assert tuple(arm.acceleration_limits) == ACCELERATION_LIMITS
    assert tuple(arm.jerk_limits) == JERK_LIMITS
    assert arm.within_limits(arm.home)


def test_set_and_read_joint_positions(scene: Scene) -> None:
    q = scene.arm.home + 0.1
    scene.arm.set_joint_positions(q)
    np.testing.assert_allclose(scene.arm.joint_positions(), q)
    with pytest.raises(ValueError, match="7 joint positions"):
        scene.arm.set_joint_positions(np.zeros(6))


def test_gripper_closes_and_opens_symmetrically(scene: Scene) -> None:
    arm = scene.arm
    arm.close()
    for _ in range(int(1.0 / SIM_DT)):
        p.stepSimulation(physicsClientId=scene.client_id)
    left, right = arm.finger_positions()
    assert left < 0.005 and right < 0.005
    arm.open()
    for _ in range(int(1.0 / SIM_DT)):
        p.stepSimulation(physicsClientId=scene.client_id)
    left, right = arm.finger_positions()
    assert left == pytest.approx(0.04, abs=2e-3) and right == pytest.approx(left, abs=2e-3)


def test_second_wrapper_adds_no_second_finger_coupling(scene: Scene) -> None:
    before = p.getNumConstraints(physicsClientId=scene.client_id)
    PandaArm(scene.client_id, scene.arm.body_id)
    assert p.getNumConstraints(physicsClientId=scene.client_id) == before == 1


def test_body_that_is_not_a_panda_is_rejected(scene: Scene) -> None:
    other = p.loadURDF("r2d2.urdf", (2.0, 0.0, 0.5), physicsClientId=scene.client_id)
    with pytest.raises(ManipulationError, match="panda_joint1"):
        PandaArm(scene.client_id, other)
