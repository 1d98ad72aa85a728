"""Tests of suite scene generation: seeded, ten objects, no overlap, attachable designated pair."""

from __future__ import annotations

import json
from pathlib import Path

import pybullet as p
import pytest

from toolsmith.worlds.catalogue import Catalogue, load_catalogue
from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.placement import MIN_CLEARANCE_M
from toolsmith.worlds.scenario import Construction, Scenario, load_scenario
from toolsmith.worlds.suites import (
    ADAPT_DESIGNATED,
    SUITES,
    TOOL_SCENARIOS,
    SuiteSpec,
    attachable_pairs,
    can_attach,
    designated_tool,
    generate_scene,
    get_suite,
    scenario_json,
)
from toolsmith.worlds.world import World

PAPER = SUITES["paper-sim"]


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


@pytest.mark.parametrize("tool", list(TOOL_SCENARIOS))
def test_ten_distinct_objects_and_an_attachable_designated_pair(
    tool: str, catalogue: Catalogue
) -> None:
    scene = generate_scene(PAPER, tool, 1, seed=0, catalogue=catalogue)
    assert len(scene.objects) == 10
    assert len(set(scene.object_names)) == 10
    assert scene.task.tool == tool
    assert scene.truth is not None
    part, handle = catalogue.spec(scene.truth.action_part), catalogue.spec(scene.truth.handle)
    assert can_attach(part, handle)
    assert scene.truth in attachable_pairs(scene.object_names, catalogue)


def test_written_scene_loads_and_builds_without_overlap(
    hit_scene: Scenario, tmp_path: Path
) -> None:
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(scenario_json(hit_scene)), encoding="utf-8")
    loaded = load_scenario(path)
    assert loaded.object_names == hit_scene.object_names
    assert loaded.truth == hit_scene.truth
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


def test_adapt_scenes_have_both_props_an_adapt_task_and_a_designated_tool(tmp_path: Path) -> None:
    adapt = SUITES["adapt-sim"]
    for task, kinds in (("fasten", {"nail", "screw"}), ("cook", {"pan", "pot"}),
                        ("clean", {"rake_zone", "pane"})):  # fmt: skip
        scene = generate_scene(adapt, task, 0, seed=1)
        assert scene.name == f"adapt-sim-{task}-00"
        assert {prop.kind for prop in scene.props} == kinds
        assert scene.task.tool == task and scene.task.adaptive and len(scene.task.uses) == 2
        assert scene.truth is not None
        assert scene.truth.tool == ADAPT_DESIGNATED[task] == designated_tool(adapt, task, 3)
        file = tmp_path / f"{scene.name}.json"
        file.write_text(json.dumps(scenario_json(scene)), encoding="utf-8")
        again = load_scenario(file)
        assert again.truth == scene.truth and again.task == scene.task
        with World.create(again) as world:  # builds: no overlap with either prop
            assert len(world.props) == 2


def test_adapt_suite_refuses_single_tools() -> None:
    with pytest.raises(ScenarioError, match=r"tools: unknown hit \(valid: fasten, cook, clean\)"):
        SuiteSpec("x", ("hit",), per_tool=1, adapt=True)
