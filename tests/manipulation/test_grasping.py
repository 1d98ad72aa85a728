from __future__ import annotations

import math

import pybullet as p
import pytest
from panda_scene import SIM_DT, Scene

from toolsmith.manipulation.execution import TrajectoryExecutor
from toolsmith.manipulation.grasping import Grasper, GraspResult, TopDownGrasp
from toolsmith.manipulation.motion_generator import MotionGenerator

BOX_HALF = (0.02, 0.02, 0.025)
BOX_XY = (0.5, 0.1)


def _grasper(scene: Scene, obstacles: list[int]) -> Grasper:
    executor = TrajectoryExecutor(scene.client_id, scene.arm, SIM_DT)
    motion = MotionGenerator(scene.client_id, scene.arm, obstacles, seed=0, dt=SIM_DT)
    return Grasper(scene.arm, executor, motion)


def _settle(scene: Scene, seconds: float = 0.3) -> None:
    for _ in range(int(seconds / SIM_DT)):
        p.stepSimulation(physicsClientId=scene.client_id)


def test_grasp_and_lift_a_small_box(scene: Scene) -> None:
    box = scene.add_box(BOX_HALF, (*BOX_XY, BOX_HALF[2]), mass=0.1)
    _settle(scene)
    grasper = _grasper(scene, [scene.plane_id, box])
    grasp = TopDownGrasp((*BOX_XY, BOX_HALF[2]), yaw=0.3)
    approached = grasper.approach(grasp)
    assert approached.success, approached.reason
    grasped = grasper.grasp(box, grasp)
    assert grasped.success, grasped.reason
    assert min(grasped.finger_forces_n) > 1.0
    z0 = p.getBasePositionAndOrientation(box, physicsClientId=scene.client_id)[0][2]
    lifted = grasper.lift(box, 0.10)
    assert lifted.success, lifted.reason
    z1 = p.getBasePositionAndOrientation(box, physicsClientId=scene.client_id)[0][2]
    assert z1 - z0 > 0.08
    assert lifted.execution is not None
    assert lifted.execution.max_tracking_error_rad is not None
    assert lifted.execution.max_tracking_error_rad < 0.05


def test_grasp_at_an_empty_spot_fails_with_a_reason(scene: Scene) -> None:
    grasper = _grasper(scene, [scene.plane_id])
    grasp = TopDownGrasp((0.45, -0.15, 0.025), yaw=0.0)
    assert grasper.approach(grasp).success
    box = scene.add_box(BOX_HALF, (0.3, 0.4, BOX_HALF[2]), mass=0.1)  # elsewhere
    result = grasper.grasp(box, grasp)
    assert isinstance(result, GraspResult)
    assert not result.success
    assert "no grip" in result.reason
    assert result.finger_forces_n == (0.0, 0.0)


def test_pick_and_place_moves_the_box(scene: Scene) -> None:
    box = scene.add_box(BOX_HALF, (*BOX_XY, BOX_HALF[2]), mass=0.1)
    _settle(scene)
    grasper = _grasper(scene, [scene.plane_id, box])
    grasp = TopDownGrasp((*BOX_XY, BOX_HALF[2]))
    for step in (grasper.approach(grasp), grasper.grasp(box, grasp), grasper.lift(box)):
        assert step.success, step.reason
    target = (0.4, -0.25)
    placed = grasper.place(box, TopDownGrasp((*target, BOX_HALF[2] + 0.003), yaw=math.pi / 2))
    assert placed.success, placed.reason
    assert grasper.retreat(ignore=(box,)).success
    _settle(scene)
    x, y, _ = p.getBasePositionAndOrientation(box, physicsClientId=scene.client_id)[0]
    assert math.dist((x, y), target) < 0.02


def test_grasp_rejects_non_finite_input() -> None:
    with pytest.raises(ValueError, match="TopDownGrasp"):
        TopDownGrasp((0.0, math.nan, 0.0))
