"""The executive's estimates: each named object's model registered to what the camera saw."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator

import numpy as np
import pytest

from toolsmith.executive.behaviours.robot import PRIOR_JITTER_RAD, told_yaws
from toolsmith.executive.estimates import REST_TOLERANCE_M, Estimator, rest_on
from toolsmith.manipulation.skills.context import SkillContext
from toolsmith.manipulation.skills.estimate import ObjectEstimate
from toolsmith.manipulation.skills.geometry import body_pose, to_world
from toolsmith.perception.point_cloud import TablePlane
from toolsmith.perception.scene_object import SceneObject
from toolsmith.perception.segmentation import declared_objects, segment_scene
from toolsmith.worlds.scenario import DEFAULT_SCENARIO, load_scenario
from toolsmith.worlds.world import World


@pytest.fixture(scope="module")
def seen() -> Iterator[tuple[SkillContext, dict[str, SceneObject]]]:
    with World.create(DEFAULT_SCENARIO) as world:
        ctx = SkillContext.from_world(world)
        segmentation = segment_scene(world.camera.capture(), declared_objects(world.scenario))
        yield ctx, {obj.name: obj for obj in segmentation.scene_objects()}


def test_every_object_of_the_default_scene_is_placed_where_it_lies(
    seen: tuple[SkillContext, dict[str, SceneObject]],
) -> None:
    ctx, scene = seen
    estimator = Estimator(ctx.specs, told_yaws(load_scenario(DEFAULT_SCENARIO), 0.0, 0))
    errors = {}
    for name, obj in scene.items():
        estimate = estimator.estimate(obj)
        low, high = ctx.spec(name).aabb_local
        middle = (low + high) / 2.0
        truth = to_world(body_pose(ctx.client_id, ctx.body(name)), middle)
        errors[name] = float(np.linalg.norm(to_world(estimate.frame, middle) - truth))
    assert len(errors) == 10
    assert sorted(errors.values())[-2] < 0.006, errors  # all but one within 6 mm
    assert max(errors.values()) < 0.012, errors


def test_a_fit_is_made_once_per_view_and_its_turn_is_the_next_prior(
    seen: tuple[SkillContext, dict[str, SceneObject]],
) -> None:
    ctx, scene = seen
    estimator = Estimator(ctx.specs, {"tongs": 2.0})
    first = estimator.fit(scene["tongs"])
    assert estimator.fit(scene["tongs"]) is first
    true_yaw = math.atan2(*body_pose(ctx.client_id, ctx.body("tongs"))[1][1::-1, 0])
    assert abs(math.remainder(first.yaw_rad - true_yaw, math.tau)) < math.radians(5.0)


def test_told_turns_are_the_scenarios_within_the_prior_jitter() -> None:
    exact = told_yaws(load_scenario(DEFAULT_SCENARIO), 0.0, 3)
    jittered = told_yaws(load_scenario(DEFAULT_SCENARIO), 0.02, 3)
    assert (
        exact.keys() == jittered.keys() == {o.name for o in load_scenario(DEFAULT_SCENARIO).objects}
    )
    offsets = [abs(math.remainder(jittered[n] - exact[n], math.tau)) for n in exact]
    assert max(offsets) <= PRIOR_JITTER_RAD and max(offsets) > 0.0
    assert told_yaws(load_scenario(DEFAULT_SCENARIO), 0.02, 3) == jittered


def test_a_fit_of_too_few_of_its_points_is_not_acted_on_nor_a_prior(
    seen: tuple[SkillContext, dict[str, SceneObject]],
) -> None:
    ctx, scene = seen
    tongs = scene["tongs"]
    estimator = Estimator(ctx.specs, {"tongs": 2.0})
    assert estimator.why_not(tongs) is None
    good_yaw = estimator.fit(tongs).yaw_rad
    # a cluster merged with a neighbour three times its size: most points are not the tongs'
    other = next(o for name, o in scene.items() if name != "tongs")
    copies = [other.points_world + np.array([0.0, 0.004 * k, 0.0]) for k in range(3)]
    blob = np.concatenate([*copies, tongs.points_world])
    merged = dataclasses.replace(tongs, points_world=blob)
    why = estimator.why_not(merged)
    assert why is not None and "under 50 %" in why, estimator.fit(merged).inlier_share
    assert estimator._yaws["tongs"] == good_yaw  # the poor fit left the prior alone


def _plane(scene: dict[str, SceneObject]) -> TablePlane:
    """The table the default scene's segmentation found."""
    with World.create(DEFAULT_SCENARIO) as world:
        cloud = segment_scene(world.camera.capture(), declared_objects(world.scenario)).cloud
    assert cloud is not None and cloud.plane is not None
    return cloud.plane


def test_a_fit_near_the_table_is_set_down_on_it_and_one_further_up_is_left(
    seen: tuple[SkillContext, dict[str, SceneObject]],
) -> None:
    ctx, scene = seen
    plane = _plane(scene)
    name = "coin"  # 2 mm thick: its height is what the top face alone pins down worst
    estimator = Estimator(ctx.specs, told_yaws(load_scenario(DEFAULT_SCENARIO), 0.0, 0))
    fitted = estimator.estimate(scene[name])
    model = estimator._models[name]

    def lowest(estimate: ObjectEstimate) -> float:
        world = model @ estimate.rotation.T + estimate.position_m
        return float((world @ plane.normal).min() + plane.offset_m)

    def raised(clearance: float) -> ObjectEstimate:
        """``fitted`` with its lowest point ``clearance`` above the plane."""
        up = np.array([0.0, 0.0, clearance - lowest(fitted)])
        return dataclasses.replace(fitted, position_m=fitted.position_m + up)

    for clearance in (0.006, -0.004, REST_TOLERANCE_M - 0.001):
        high = raised(clearance)
        down = rest_on(high, model, plane)
        assert abs(lowest(down)) < 1e-9
        assert np.allclose(down.position_m[:2], high.position_m[:2])
        assert down.rotation is high.rotation or np.array_equal(down.rotation, high.rotation)
    on_another = raised(REST_TOLERANCE_M + 0.001)
    assert rest_on(on_another, model, plane) is on_another
    assert abs(lowest(estimator.estimate(scene[name], plane))) < 1e-9


def test_setting_fits_down_on_the_table_brings_them_nearer_the_truth(
    seen: tuple[SkillContext, dict[str, SceneObject]],
) -> None:
    ctx, scene = seen
    plane = _plane(scene)
    estimator = Estimator(ctx.specs, told_yaws(load_scenario(DEFAULT_SCENARIO), 0.0, 0))
    height_errors = {}
    for name, obj in scene.items():
        low, high = ctx.spec(name).aabb_local
        middle = (low + high) / 2.0
        truth = to_world(body_pose(ctx.client_id, ctx.body(name)), middle)
        for support in (None, plane):
            estimate = estimator.estimate(obj, support)
            error = abs(float(to_world(estimate.frame, middle)[2] - truth[2]))
            height_errors.setdefault(support is None, []).append(error)
    fitted, rested = np.asarray(height_errors[True]), np.asarray(height_errors[False])
    # fitted: up to 2.3 mm off in height (the coin, the plate, the square); set down: 0.2 mm
    assert rested.max() < 0.001 < fitted.max(), (fitted, rested)
