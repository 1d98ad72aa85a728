from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest
from panda_scene import Scene

from toolsmith.manipulation.collision import Attachment, CollisionChecker, interpolate
from toolsmith.manipulation.kinematics import current_end_effector_pose, solve_ik
from toolsmith.worlds.pose import Pose

DOWN = p.getQuaternionFromEuler((math.pi, 0.0, 0.0))
SELF_COLLIDING = np.array([0.81, -0.84, -2.72, -3.09, 1.86, 3.48, 0.63])


def _reach(scene: Scene, x: float, y: float, z: float) -> np.ndarray:
    q = solve_ik(scene.arm, Pose((x, y, z), DOWN), seed=0)
    assert q is not None
    return q


def test_home_is_free_and_box_at_the_hand_collides(scene: Scene) -> None:
    q = _reach(scene, 0.5, 0.0, 0.2)
    box = scene.add_box((0.03, 0.03, 0.03), (0.5, 0.0, 0.25))
    free = CollisionChecker(scene.client_id, scene.arm, [scene.plane_id])
    blocked = CollisionChecker(scene.client_id, scene.arm, [scene.plane_id, box])
    assert free.is_free(scene.arm.home) and free.is_free(q)
    assert blocked.is_free(scene.arm.home)
    assert not blocked.is_free(q)
    np.testing.assert_array_equal(scene.arm.joint_positions(), scene.arm.home)


def test_path_through_a_box_is_not_free(scene: Scene) -> None:
    qa, qb = _reach(scene, 0.45, 0.3, 0.12), _reach(scene, 0.45, -0.3, 0.12)
    wall = scene.add_box((0.12, 0.02, 0.15), (0.45, 0.0, 0.15))
    checker = CollisionChecker(scene.client_id, scene.arm, [scene.plane_id, wall])
    assert checker.is_free(qa) and checker.is_free(qb)
    assert not checker.path_is_free(qa, qb, step_rad=0.05)


def test_self_collision_of_non_adjacent_links(scene: Scene) -> None:
    checker = CollisionChecker(scene.client_id, scene.arm, [])
    assert not checker.is_free(SELF_COLLIDING)
    unchecked = CollisionChecker(scene.client_id, scene.arm, [], self_collision=False)
    assert unchecked.is_free(SELF_COLLIDING)
    adjacent = {(a, b) for a, b in checker.self_pairs if abs(a - b) == 1 and max(a, b) < 7}
    assert not adjacent


def test_attached_body_is_checked_against_obstacles(scene: Scene) -> None:
    cid = scene.client_id
    scene.arm.set_joint_positions(_reach(scene, 0.5, 0.0, 0.3))
    held_z = current_end_effector_pose(scene.arm).position[2] - 0.06
    held = scene.add_box((0.02, 0.02, 0.04), (0.5, 0.0, held_z))
    attachment = Attachment.from_current(scene.arm, held)
    low = _reach(scene, 0.5, 0.0, 0.15)
    obstacle = scene.add_box((0.05, 0.05, 0.02), (0.5, 0.0, 0.03))
    scene.arm.set_joint_positions(scene.arm.home)
    bare = CollisionChecker(cid, scene.arm, [obstacle])
    loaded = CollisionChecker(cid, scene.arm, [obstacle], attached=[attachment])
    assert bare.is_free(low)
    assert not loaded.is_free(low)
    assert p.getBasePositionAndOrientation(held, physicsClientId=cid)[0][2] == pytest.approx(held_z)


def test_interpolate_respects_the_step() -> None:
    qs = interpolate(np.zeros(7), np.full(7, 0.33), step_rad=0.05)
    assert qs.shape == (8, 7)
    assert np.max(np.abs(np.diff(qs, axis=0))) <= 0.05 + 1e-12
    with pytest.raises(ValueError, match="step_rad"):
        interpolate(np.zeros(7), np.ones(7), step_rad=0.0)
