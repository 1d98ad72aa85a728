"""The executive's estimates: each named object's model registered to what the camera saw."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator

import numpy as np
import pytest

from toolsmith.executive.behaviours.robot import PRIOR_JITTER_RAD, told_yaws
from toolsmith.executive.estimates import Estimator
from toolsmith.manipulation.skills.context import SkillContext
from toolsmith.manipulation.skills.geometry import body_pose, to_world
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
