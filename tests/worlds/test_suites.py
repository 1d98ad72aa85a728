"""Tests of suite scene generation: seeded, drawn uniformly, foreign objects, perturbed copies."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from toolsmith.worlds.catalogue import Catalogue, load_catalogue
from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.foreign import missing_families, training_may_see
from toolsmith.worlds.layout import is_on_table, is_reachable
from toolsmith.worlds.placement import MIN_CLEARANCE_M
from toolsmith.worlds.scenario import Construction, Scenario, load_scenario
from toolsmith.worlds.suites import (
    COPY_JITTER_DEG,
    COPY_JITTER_M,
    FOREIGN_PER_SCENE,
    OBJECT_MARGIN_M,
    OBJECT_MIN_X_M,
    PROP_DRAW_M,
    SUITES,
    TOOL_SCENARIOS,
    SuiteSpec,
    attachable_pairs,
    can_attach,
    generate_scene,
    get_suite,
    perturbed_copy,
    scenario_json,
)
from toolsmith.worlds.world import World

PAPER = SUITES["paper-sim"]

pytestmark = pytest.mark.skipif(
    bool(missing_families()),
    reason=f"foreign mesh folders absent ({', '.join(missing_families())}; ../shared/data)",
)


@pytest.fixture(scope="module")
def catalogue() -> Catalogue:
    return load_catalogue()


@pytest.fixture(scope="module")
def hit_scene() -> Scenario:
    return generate_scene(PAPER, "hit", 0, seed=5)


def test_generation_is_seeded(hit_scene: Scenario) -> None:
    again = generate_scene(PAPER, "hit", 0, seed=5)
    assert scenario_json(again) == scenario_json(hit_scene)
    other = generate_scene(PAPER, "hit", 0, seed=5, attempt=1)
    assert scenario_json(other) != scenario_json(hit_scene)


def _yaw(quaternion: tuple[float, float, float, float]) -> float:
    qx, qy, qz, qw = quaternion
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


@pytest.mark.parametrize("tool", list(TOOL_SCENARIOS))
def test_ten_objects_three_test_only_foreign_no_designated_pair(
    tool: str, catalogue: Catalogue
) -> None:
    scene = generate_scene(PAPER, tool, 1, seed=0, catalogue=catalogue)
    assert len(scene.objects) == 10 and len(set(scene.object_names)) == 10
    assert scene.task.tool == tool and scene.truth is None
    specs = [catalogue.spec(n) for n in scene.object_names]
    foreign = [s for s in specs if s.family != "catalogue"]
    assert len(foreign) == FOREIGN_PER_SCENE
    assert not any(training_may_see(s.family, s.source) for s in foreign)
    assert all(s.core for s in specs if s.family == "catalogue")
    for placed in scene.objects:
        x, y, _ = placed.pose.position
        assert is_on_table(x, y, OBJECT_MARGIN_M) and is_reachable(x, y) and x >= OBJECT_MIN_X_M
    built_in = load_scenario(TOOL_SCENARIOS[tool]).props
    for prop, home in zip(scene.props, built_in, strict=True):
        dx, dy = np.abs(np.subtract(prop.pose.position[:2], home.pose.position[:2]))
        assert dx <= PROP_DRAW_M[0] + 1e-9 and dy <= PROP_DRAW_M[1] + 1e-9


def test_positions_and_yaws_are_spread_over_the_table(catalogue: Catalogue) -> None:
    scenes = [generate_scene(PAPER, "rake", i, seed=3, catalogue=catalogue) for i in range(4)]
    xy = np.array([o.pose.position[:2] for s in scenes for o in s.objects])
    yaws = np.array([_yaw(o.pose.quaternion) for s in scenes for o in s.objects])
    assert np.ptp(xy[:, 0]) > 0.4 and np.ptp(xy[:, 1]) > 0.6  # not a fixed layout
    assert (yaws < -math.pi / 2).any() and (yaws > math.pi / 2).any()  # any heading


def test_perturbed_copies_move_every_object_a_little_and_are_reproducible(
    hit_scene: Scenario,
) -> None:
    copies = [perturbed_copy(hit_scene, k) for k in range(3)]
    assert scenario_json(perturbed_copy(hit_scene, 1)) == scenario_json(copies[1])
    assert len({c.seed for c in copies} | {hit_scene.seed}) == 4
    for copy in copies:
        assert copy.name.startswith(hit_scene.name + "-copy") and copy.props == hit_scene.props
        for moved, placed in zip(copy.objects, hit_scene.objects, strict=True):
            assert moved.name == placed.name
            shift = np.subtract(moved.pose.position[:2], placed.pose.position[:2])
            assert np.all(np.abs(shift) <= COPY_JITTER_M + 1e-9)
            turn = math.degrees(_yaw(moved.pose.quaternion) - _yaw(placed.pose.quaternion))
            assert abs((turn + 180) % 360 - 180) <= COPY_JITTER_DEG + 1e-6
    assert scenario_json(copies[0])["objects"] != scenario_json(copies[1])["objects"]


def test_written_scene_loads_and_builds_without_overlap(
    hit_scene: Scenario, tmp_path: Path
) -> None:
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(scenario_json(hit_scene)), encoding="utf-8")
    loaded = load_scenario(path)
    assert loaded.object_names == hit_scene.object_names
    assert loaded.truth is None
    with World.create(loaded) as world:
        bodies = list(world.bodies.values())
        for i, body in enumerate(bodies):
            for other in bodies[i + 1 :]:
                points = p.getClosestPoints(
                    body, other, MIN_CLEARANCE_M, physicsClientId=world.client_id
                )
                assert not points


def test_static_rules(catalogue: Catalogue) -> None:
    spec = catalogue.spec
    assert can_attach(spec("yellow_foam"), spec("screwdriver_large"))
    assert not can_attach(spec("metal_square"), spec("screwdriver_large"))
    assert can_attach(spec("coin"), spec("pliers"))
    assert can_attach(spec("metal_square"), spec("wood_long_endPoint"))
    assert not can_attach(spec("coin"), spec("wood_long_endPoint"))
    assert not can_attach(spec("tongs"), spec("tongs"))
    pairs = attachable_pairs(("metal_square", "wood_long_endPoint", "coin"), catalogue)
    assert pairs == [
        Construction("wood_long_endPoint", "metal_square"),
        Construction("metal_square", "wood_long_endPoint"),
    ]


def test_unknown_names_list_the_valid_ones() -> None:
    valid = r"\(valid: paper-sim, adapt-sim\)"
    with pytest.raises(ScenarioError, match=r"unknown suite 'nope' " + valid):
        get_suite("nope")
    with pytest.raises(ScenarioError, match=r"unknown tool 'saw'.*valid: hit, screw"):
        generate_scene(PAPER, "saw", 0, seed=0)


def test_adapt_scenes_have_both_props_and_an_adapt_task(tmp_path: Path) -> None:
    adapt = SUITES["adapt-sim"]
    for task, kinds in (("fasten", {"nail", "screw"}), ("cook", {"pan", "pot"}),
                        ("clean", {"rake_zone", "pane"})):  # fmt: skip
        scene = generate_scene(adapt, task, 0, seed=1)
        assert scene.name == f"adapt-sim-{task}-00"
        assert {prop.kind for prop in scene.props} == kinds
        assert scene.task.tool == task and scene.task.adaptive and len(scene.task.uses) == 2
        assert scene.truth is None
        file = tmp_path / f"{scene.name}.json"
        file.write_text(json.dumps(scenario_json(scene)), encoding="utf-8")
        again = load_scenario(file)
        assert again.task == scene.task
        with World.create(again) as world:  # builds: no overlap with either prop
            assert len(world.props) == 2


def test_adapt_suite_refuses_single_tools() -> None:
    with pytest.raises(ScenarioError, match=r"tools: unknown hit \(valid: fasten, cook, clean\)"):
        SuiteSpec("x", ("hit",), per_tool=1, adapt=True)
