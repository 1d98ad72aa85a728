from __future__ import annotations

import itertools
import math

import numpy as np
import pybullet as p
import pytest
from panda_scene import Scene

from toolsmith.manipulation.collision import CollisionChecker, interpolate
from toolsmith.manipulation.kinematics import solve_ik
from toolsmith.manipulation.motion_planning import PlannerConfig, plan_joint_path
from toolsmith.worlds.pose import Pose

DOWN = p.getQuaternionFromEuler((math.pi, 0.0, 0.0))


@pytest.fixture
def walled(scene: Scene) -> tuple[CollisionChecker, np.ndarray, np.ndarray]:
    qa = solve_ik(scene.arm, Pose((0.45, 0.3, 0.12), DOWN), seed=0)
    qb = solve_ik(scene.arm, Pose((0.45, -0.3, 0.12), DOWN), seed=0)
    assert qa is not None and qb is not None
    wall = scene.add_box((0.12, 0.02, 0.15), (0.45, 0.0, 0.15))
    return CollisionChecker(scene.client_id, scene.arm, [scene.plane_id, wall]), qa, qb


def test_free_straight_path_is_returned_as_is(scene: Scene) -> None:
    checker = CollisionChecker(scene.client_id, scene.arm, [scene.plane_id])
    goal = scene.arm.home + np.array([0.5, 0.1, 0.0, 0.2, 0.0, 0.0, 0.3])
    path = plan_joint_path(checker, scene.arm.home, goal, seed=0)
    assert path is not None and len(path) == 2


def test_rrt_goes_around_a_box(walled: tuple[CollisionChecker, np.ndarray, np.ndarray]) -> None:
    checker, qa, qb = walled
    assert not checker.path_is_free(qa, qb)
    path = plan_joint_path(checker, qa, qb, seed=0)
    assert path is not None and len(path) > 2
    np.testing.assert_array_equal(path[0], qa)
    np.testing.assert_array_equal(path[-1], qb)
    for a, b in itertools.pairwise(path):
        assert checker.configurations_are_free(interpolate(a, b, step_rad=0.02))


def test_planning_is_deterministic_for_a_seed(
    walled: tuple[CollisionChecker, np.ndarray, np.ndarray],
) -> None:
    checker, qa, qb = walled
    first = plan_joint_path(checker, qa, qb, seed=7)
    second = plan_joint_path(checker, qa, qb, seed=7)
    assert first is not None and second is not None
    assert len(first) == len(second)
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)


def test_failures_are_none(walled: tuple[CollisionChecker, np.ndarray, np.ndarray]) -> None:
    checker, qa, qb = walled
    assert plan_joint_path(checker, qa, qb, seed=0, config=PlannerConfig(max_iterations=1)) is None
    inside = solve_ik(checker.arm, Pose((0.45, 0.0, 0.2), DOWN), seed=0)
    assert inside is not None
    assert plan_joint_path(checker, qa, inside, seed=0) is None
    outside = checker.arm.upper_limits + 0.1
    assert plan_joint_path(checker, qa, outside, seed=0) is None


def test_planner_config_is_validated() -> None:
    with pytest.raises(ValueError, match="extend_rad"):
        PlannerConfig(extend_rad=0.0)
