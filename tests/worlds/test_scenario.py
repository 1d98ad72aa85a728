"""Scenario files: the built-in ones, and validation errors that name the file and the field."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from toolsmith.worlds.catalogue import load_catalogue
from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.layout import TABLE_TOP_Z_M, is_reachable
from toolsmith.worlds.props import PROP_KINDS
from toolsmith.worlds.scenario import (
    DEFAULT_SCENARIO,
    DOMAIN_TOOLS,
    builtin_scenarios,
    load_scenario,
    part_binding,
    pddl_files,
)

VALID: dict[str, Any] = {
    "name": "test-flip",
    "domain": "cooking",
    "seed": 3,
    "task": {"tool": "flip", "description": "Flip it."},
    "objects": [
        {"name": "metal_square", "x": 0.4, "y": 0.1, "yaw_deg": 30},
        {"name": "tongs", "x": 0.5, "y": -0.1, "z": 0.7, "quaternion": [0, 0, 0, 1]},
    ],
    "props": [{"kind": "pan", "x": 0.5, "y": -0.3, "parameters": {"pan_radius_m": 0.1}}],
    "truth": {"action_part": "metal_square", "handle": "tongs"},
}


def write(tmp_path: Path, data: object, name: str = "flip.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def edited(**changes: Any) -> dict[str, Any]:
    data = json.loads(json.dumps(VALID))
    data.update(changes)
    return data


def test_builtin_scenarios_cover_every_tool_and_domain() -> None:
    builtins = builtin_scenarios()
    assert DEFAULT_SCENARIO in builtins
    scenarios = [load_scenario(name) for name in builtins]
    assert {s.task.tool for s in scenarios} == {t for ts in DOMAIN_TOOLS.values() for t in ts}
    assert {s.domain for s in scenarios} == set(DOMAIN_TOOLS)
    for name, scenario in zip(builtins, scenarios, strict=True):
        assert scenario.name == name == scenario.source.stem  # type: ignore[union-attr]


def test_default_scenario_is_fried_eggs_with_ten_objects() -> None:
    scenario = load_scenario(DEFAULT_SCENARIO)
    assert (scenario.domain, scenario.task.tool) == ("cooking", "flip")
    assert len(scenario.objects) == 10
    assert scenario.truth is not None
    assert (scenario.truth.action_part, scenario.truth.handle) == ("metal_square", "tongs")
    assert [prop.kind for prop in scenario.props] == ["pan"]


@pytest.mark.parametrize("name", sorted(builtin_scenarios()))
def test_builtin_objects_are_catalogue_objects_within_reach(name: str) -> None:
    catalogue = load_catalogue()
    scenario = load_scenario(name)
    assert len(scenario.objects) >= 6
    for placed in scenario.objects:
        assert placed.name in catalogue
        assert placed.on_table and placed.pose.position[2] == TABLE_TOP_Z_M
        assert is_reachable(*placed.pose.position[:2]), placed.name
    for prop in scenario.props:
        assert prop.kind in PROP_KINDS
        assert is_reachable(*prop.pose.position[:2])


def test_poses_props_and_parameters_are_read(tmp_path: Path) -> None:
    scenario = load_scenario(write(tmp_path, VALID))
    square, tongs = scenario.objects
    assert square.pose.position == (0.4, 0.1, TABLE_TOP_Z_M) and square.on_table
    assert square.pose.quaternion[2] == pytest.approx(math.sin(math.radians(15)))
    assert tongs.pose.position == (0.5, -0.1, 0.7) and not tongs.on_table
    assert scenario.props[0].parameters == {"pan_radius_m": 0.1}
    with pytest.raises(TypeError):
        scenario.props[0].parameters["pan_radius_m"] = 1  # type: ignore[index]
    assert scenario.seed == 3 and scenario.source == tmp_path / "flip.json"
    assert part_binding(scenario) == {"obj0": "metal_square", "obj1": "tongs"}


def test_nested_parameters_are_frozen(tmp_path: Path) -> None:
    data = edited(props=[{"kind": "pan", "x": 0.5, "y": -0.3, "parameters": {"a": [1, {"b": 2}]}}])
    parameters = load_scenario(write(tmp_path, data)).props[0].parameters
    assert parameters["a"] == (1, {"b": 2})
    assert isinstance(parameters["a"], tuple)


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (
            edited(objects=[{"name": 7, "x": 0.4, "y": 0.1}]),
            r"^flip\.json: objects\[0\]\.name: expected a non-empty string, got 7$",
        ),
        (
            edited(objects=[VALID["objects"][0], {"x": 0.4, "y": 0.3}]),
            r"^flip\.json: objects\[1\]\.name: missing required field$",
        ),
        (
            edited(objects=[{"name": "coin", "x": "0.4", "y": 0.1}]),
            r"flip\.json: objects\[0\]\.x: expected a finite number, got '0\.4'",
        ),
        (
            edited(objects=[{"name": "coin", "x": 2.0, "y": 0.1}]),
            r"flip\.json: objects\[0\]: x, y: \(2, 0\.1\) is off the table top",
        ),
        (
            edited(
                objects=[
                    {"name": "coin", "x": 0.4, "y": 0.1, "yaw_deg": 3, "quaternion": [0, 0, 0, 1]}
                ]
            ),
            r"objects\[0\]\.quaternion: give either yaw_deg or quaternion",
        ),
        (
            edited(objects=[{"name": "coin", "x": 0.4, "y": 0.1, "quaternion": [0, 0, 0]}]),
            r"objects\[0\]\.quaternion: expected 4 numbers",
        ),
        (
            edited(objects=[{"name": "coin", "x": 0.4, "y": 0.1, "colour": "red"}]),
            r"objects\[0\]\.colour: unknown field \(allowed: name, quaternion, x, y, yaw_deg, z\)",
        ),
        (
            edited(
                objects=[{"name": "coin", "x": 0.4, "y": 0.1}, {"name": "coin", "x": 0.5, "y": 0.2}]
            ),
            r"flip\.json: objects\[1\]\.name: 'coin' is already objects\[0\]",
        ),
        (
            edited(domain="gardening"),
            r"flip\.json: domain: expected one of woodworking, cooking, cleaning, got 'gardening'",
        ),
        (
            edited(task={"tool": "hit", "description": "x"}),
            r"flip\.json: task\.tool: 'hit' is not a cooking task "
            r"\(expected one of flip, scoop, cook\)",
        ),
        (
            edited(task={"tool": "saw", "description": "x"}),
            r"flip\.json: task\.tool: expected one of hit, screw, flip, scoop, rake, squeegee",
        ),
        (edited(task={"tool": "flip"}), r"flip\.json: task\.description: missing required field"),
        (edited(name="Flip Eggs"), r"flip\.json: name: expected lower-case words joined by '-'"),
        (edited(seed=-1), r"flip\.json: seed: expected an integer >= 0, got -1"),
        (edited(seed=1.5), r"flip\.json: seed: expected an integer, got 1\.5"),
        (
            edited(truth={"action_part": "coin", "handle": "tongs"}),
            r"flip\.json: truth\.action_part: 'coin' is not among the objects",
        ),
        (
            edited(props=[{"kind": "pan", "x": 0.5, "y": -0.3, "parameters": [1]}]),
            r"flip\.json: props\[0\]\.parameters: expected an object, got \[1\]",
        ),
        (
            edited(props=[{"kind": "pan", "x": 0.5, "y": -0.3, "quaternion": [0, 0, 0, 1]}]),
            r"flip\.json: props\[0\]\.quaternion: unknown field",
        ),
        (edited(objects={"name": "coin"}), r"flip\.json: objects: expected a list"),
        (
            {
                **{k: v for k, v in VALID.items() if k != "truth"},
                "objects": [{"name": "coin", "x": 0.4, "y": 0.1}],
            },
            r"flip\.json: objects: expected at least 2 \(a tool needs .*\), got 1",
        ),
        (edited(extra=1), r"flip\.json: extra: unknown field \(allowed: "),
        ([1, 2], r"^flip\.json: expected a JSON object at the top, got \[1, 2\]$"),
    ],
)
def test_malformed_scenarios_name_file_and_field(tmp_path: Path, data: object, match: str) -> None:
    with pytest.raises(ScenarioError, match=match):
        load_scenario(write(tmp_path, data))


def test_invalid_json_names_line_and_column(tmp_path: Path) -> None:
    path = tmp_path / "broken.json"
    path.write_text('{"name": "x",\n  "domain": }', encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"^broken\.json:2:13: invalid JSON"):
        load_scenario(path)


def test_unknown_names_and_missing_files() -> None:
    with pytest.raises(
        ScenarioError, match=r"unknown scenario 'eggs' \(built-in: .*cooking-flip-eggs"
    ):
        load_scenario("eggs")
    with pytest.raises(ScenarioError, match=r"no such scenario file"):
        load_scenario(Path("/nonexistent/flip.json"))


def test_pddl_files_of_builtin_and_other_scenarios(tmp_path: Path) -> None:
    domain, problem = pddl_files(load_scenario(DEFAULT_SCENARIO))
    assert domain.name == "domain.pddl" and problem.name == "cooking-flip-eggs.pddl"
    with pytest.raises(
        ScenarioError, match=r"scenario 'test-flip': no PDDL file .*test-flip\.pddl"
    ):
        pddl_files(load_scenario(write(tmp_path, VALID)))
