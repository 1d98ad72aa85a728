"""The simulated robot aims its skills at what the camera saw, never at the simulator's truth."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from types import SimpleNamespace

import numpy as np
import pytest

from toolsmith.executive.behaviours.robot import SimRobot, told_yaws
from toolsmith.manipulation.skills import SkillContext, run_skill
from toolsmith.manipulation.skills.geometry import body_pose
from toolsmith.perception.scene_object import SceneObject
from toolsmith.perception.segmentation import declared_objects, segment_scene
from toolsmith.worlds.scenario import DEFAULT_SCENARIO
from toolsmith.worlds.world import World


@pytest.fixture
def robot_and_scene() -> Iterator[tuple[SimRobot, dict[str, SceneObject]]]:
    with World.create(DEFAULT_SCENARIO) as world:
        ctx = SkillContext.from_world(world)
        robot = SimRobot(world, ctx, told_yaws(world.scenario, 0.0, world.seed))
        segmentation = segment_scene(world.camera.capture(), declared_objects(world.scenario))
        yield robot, {obj.name: obj for obj in segmentation.scene_objects()}


def test_a_skill_on_an_object_out_of_view_fails_without_moving(
    robot_and_scene: tuple[SimRobot, dict[str, SceneObject]],
) -> None:
    robot, scene = robot_and_scene
    assert robot.ctx.aim_at_truth is False
    scene["tongs"] = dataclasses.replace(scene["tongs"], in_view=False)
    robot.believe(scene)
    result = run_skill(robot.relocate("tongs", (0.5, 0.2)))
    assert not result.success
    assert result.reason == "tongs is not perceived (not in the latest camera frame)"
    assert result.sim_time_s == 0.0


def test_a_skill_on_an_object_never_found_fails_and_one_seen_is_aimed_at_its_estimate(
    robot_and_scene: tuple[SimRobot, dict[str, SceneObject]],
) -> None:
    robot, scene = robot_and_scene
    del scene["tongs"]
    robot.believe(scene)
    result = run_skill(robot.relocate("tongs", (0.5, 0.2)))
    assert result.reason == "tongs is not perceived (the camera has not found it)"
    robot.relocate("metal_square", (0.5, 0.2))  # aims: the estimate is handed to the skill
    estimate = robot.ctx.estimates["metal_square"]
    assert robot.seen_at["metal_square"] is not None
    truth = body_pose(robot.ctx.client_id, robot.ctx.body("metal_square"))[0]
    assert np.linalg.norm(estimate.position_m - truth) < 0.01
    assert set(robot.ctx.estimates) == {"metal_square"} and robot.ctx.unseen == {}


def test_the_plane_the_robot_is_told_sets_its_flat_estimates_down_and_is_kept_until_replaced(
    robot_and_scene: tuple[SimRobot, dict[str, SceneObject]],
) -> None:
    from toolsmith.perception.point_cloud import extract_object_points
    from toolsmith.perception.registration import object_model

    robot, scene = robot_and_scene
    plane = extract_object_points(robot.capture()).plane
    model = object_model(robot.ctx.spec("coin"))

    def clearance() -> float:
        estimate = robot.ctx.estimates["coin"]
        world = model @ estimate.rotation.T + estimate.position_m
        return float((world @ plane.normal).min() + plane.offset_m)

    robot.believe(scene)
    robot.relocate("coin", (0.5, 0.2))
    assert abs(clearance()) > 0.001  # the fit alone: the 2 mm coin sits about 2 mm high
    robot.believe(scene, plane)
    robot.relocate("coin", (0.5, 0.2))
    assert abs(clearance()) < 1e-9
    robot.believe(scene)  # no plane: the one told before is kept
    robot.relocate("coin", (0.5, 0.2))
    assert abs(clearance()) < 1e-9


def test_the_props_readings_reach_the_use_skill_and_an_unread_prop_says_why() -> None:
    from toolsmith.executive.behaviours.perceive import read_prop_parts
    from toolsmith.executive.plan_mapping import USE
    from toolsmith.perception.prop_readings import PropReading
    from toolsmith.worlds.props.registry import told_params

    with World.create("woodworking-hit-nail") as world:
        ctx = SkillContext.from_world(world)
        robot = SimRobot(world, ctx, told_yaws(world.scenario, 0.0, world.seed))
        services = SimpleNamespace(told_props=tuple(told_params(p) for p in world.props))
        readings = read_prop_parts(services, world.camera.capture())  # type: ignore[arg-type]
        step = SimpleNamespace(kind=USE, tool="hit", label="use hit")
        robot.believe({}, None, readings)
        robot.skill(step)  # type: ignore[arg-type]
        estimate = ctx.prop_estimates["nail"]
        truth = np.asarray(world.props[0].target_position())
        assert np.linalg.norm(estimate.target_m - truth) < 0.002 and ctx.props_unseen == {}
        robot.believe({}, None, {"nail": PropReading.unread("nail", 0, "no camera point")})
        robot.skill(step)  # type: ignore[arg-type]
        assert ctx.prop_estimates == {} and ctx.props_unseen == {"nail": "no camera point"}
        robot.believe({})  # no readings given: the last ones are kept
        robot.skill(step)  # type: ignore[arg-type]
        assert ctx.props_unseen == {"nail": "no camera point"}
