"""Tests of planner.scene_sets: the real example manifests, manifest errors, and generation."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from toolsmith.planner.data import DEFAULT_SCORES, DEFAULT_SET
from toolsmith.planner.errors import ScoreError
from toolsmith.planner.feature_score import TOOLS, is_attachable
from toolsmith.planner.grounding import ground
from toolsmith.planner.pddl.parsing import parse_domain, parse_problem
from toolsmith.planner.scene_sets import (
    TOOL_DOMAINS,
    SceneSet,
    check_scene_for_task,
    check_scene_scores,
    find_scene_sets,
    generate_scene_sets,
    load_scene_set,
    write_scene_set,
)
from toolsmith.planner.score_table import TableScoreSource
from toolsmith.planner.task import Task
from toolsmith.worlds.files import write_atomic

VALID = {
    "tool": "flip",
    "domain": "cooking",
    "objects": ["a", "b", "c", "d"],
    "truth": {"action_part": "b", "handle": "d"},
}


def write_json(tmp_path: Path, data: object, name: str = "case.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(data, indent=1), encoding="utf-8")
    return path


def test_real_flip_example(shared_data: Path) -> None:
    path = shared_data / "examples" / "flip_example.json"
    scene = load_scene_set(path)
    assert scene.name == "flip_example"
    assert (scene.tool, scene.domain) == ("flip", "cooking")
    assert len(scene.objects) == 10
    assert scene.objects[0] == "beans_tin"
    assert scene.truth == ("metal_square", "tongs")
    assert scene.binding["obj0"] == "beans_tin"
    assert scene.binding["obj9"] == "yellow_foam"
    assert scene.clouds == {}
    assert scene.source == str(path)


def test_real_squeegee_example(shared_data: Path) -> None:
    scene = load_scene_set(shared_data / "examples" / "squeegee_example.json")
    assert (scene.tool, scene.domain) == ("squeegee", "cleaning")
    assert scene.truth == ("yellow_foam", "screwdriver_large")
    assert scene.clouds["beans_tin"] == "beans_tin.ply"
    assert len(scene.clouds) == 4
    assert list(scene.binding) == [f"obj{i}" for i in range(10)]


def test_real_examples_objects_are_in_the_real_tables(shared_data: Path, real_scores: Path) -> None:
    source = TableScoreSource(real_scores)
    for scene in find_scene_sets(shared_data / "examples"):
        for name in scene.objects:
            source.features(name)
        part, handle = (source.features(n) for n in scene.truth)
        assert is_attachable(part, handle)


def test_embedded_manifest() -> None:
    scene = load_scene_set(DEFAULT_SET)
    assert scene.truth == ("plastic_lid", "kitchen_tongs")
    assert scene.binding["obj3"] == "plastic_lid"


def test_valid_manifest(tmp_path: Path) -> None:
    scene = load_scene_set(write_json(tmp_path, VALID))
    assert scene.objects == ("a", "b", "c", "d")
    assert scene.truth == ("b", "d")


def test_object_that_is_not_a_string(tmp_path: Path) -> None:
    path = write_json(tmp_path, {**VALID, "objects": ["a", "b", "c", 7]})
    with pytest.raises(
        ScoreError, match=re.escape(f"{path}: objects[3]: expected a string, got 7")
    ):
        load_scene_set(path)


def test_truth_handle_not_in_objects(tmp_path: Path) -> None:
    path = write_json(tmp_path, {**VALID, "truth": {"action_part": "a", "handle": "z"}})
    with pytest.raises(ScoreError, match=re.escape(f"{path}: truth.handle: 'z' is not in objects")):
        load_scene_set(path)


def test_truth_action_part_not_in_objects(tmp_path: Path) -> None:
    path = write_json(tmp_path, {**VALID, "truth": {"action_part": "q", "handle": "a"}})
    with pytest.raises(ScoreError, match=re.escape("truth.action_part: 'q' is not in objects")):
        load_scene_set(path)


def test_invalid_json_names_the_line(tmp_path: Path) -> None:
    path = tmp_path / "case.json"
    path.write_text('{"tool": "flip",\n "domain": "cooking",\n "objects": [,]}\n', encoding="utf-8")
    with pytest.raises(ScoreError, match=re.escape(f"{path}:3:") + r"\d+: invalid JSON: "):
        load_scene_set(path)


@pytest.mark.parametrize("missing", ["tool", "domain", "objects", "truth"])
def test_missing_field(tmp_path: Path, missing: str) -> None:
    data = {k: v for k, v in VALID.items() if k != missing}
    path = write_json(tmp_path, data)
    with pytest.raises(ScoreError, match=re.escape(f"{path}: missing field '{missing}'")):
        load_scene_set(path)


def test_missing_truth_field(tmp_path: Path) -> None:
    path = write_json(tmp_path, {**VALID, "truth": {"action_part": "a"}})
    with pytest.raises(ScoreError, match=re.escape(f"{path}: truth: missing field 'handle'")):
        load_scene_set(path)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("objects", "abc", "objects: expected list, got str"),
        ("truth", ["a", "b"], "truth: expected dict, got list"),
        ("tool", 3, "tool: expected str, got int"),
        ("clouds", [], "clouds: expected an object"),
    ],
)
def test_field_of_the_wrong_kind(tmp_path: Path, field: str, value: object, message: str) -> None:
    path = write_json(tmp_path, {**VALID, field: value})
    with pytest.raises(ScoreError, match=re.escape(f"{path}: {message}")):
        load_scene_set(path)


def test_unknown_tool(tmp_path: Path) -> None:
    path = write_json(tmp_path, {**VALID, "tool": "hammer"})
    with pytest.raises(ScoreError, match=re.escape(f"{path}: tool: expected one of hit, screw")):
        load_scene_set(path)


def test_duplicate_objects(tmp_path: Path) -> None:
    path = write_json(tmp_path, {**VALID, "objects": ["a", "b", "a", "d"]})
    with pytest.raises(ScoreError, match=re.escape(f"{path}: objects: names must be distinct")):
        load_scene_set(path)


def test_not_an_object(tmp_path: Path) -> None:
    path = write_json(tmp_path, ["flip"])
    with pytest.raises(ScoreError, match=re.escape(f"{path}: expected a JSON object")):
        load_scene_set(path)


def test_missing_manifest(tmp_path: Path) -> None:
    path = tmp_path / "nope.json"
    with pytest.raises(ScoreError, match=re.escape(f"{path}: no such manifest")):
        load_scene_set(path)


def test_find_scene_sets_errors(tmp_path: Path) -> None:
    with pytest.raises(ScoreError, match="no such folder of scene sets"):
        find_scene_sets(tmp_path / "nope")
    with pytest.raises(ScoreError, match=r"no \*\.json scene-set manifests found"):
        find_scene_sets(tmp_path)


@pytest.fixture(scope="module")
def real_source(real_scores: Path) -> TableScoreSource:
    return TableScoreSource(real_scores)


def test_generate_scene_sets_is_deterministic(real_source: TableScoreSource) -> None:
    first = generate_scene_sets(real_source, per_tool=3, seed=7)
    again = generate_scene_sets(real_source, per_tool=3, seed=7)
    other = generate_scene_sets(real_source, per_tool=3, seed=8)
    assert first == again
    assert [s.objects for s in first] != [s.objects for s in other]


@pytest.mark.parametrize("per_tool", [1, 4])
def test_generated_scene_sets_are_valid_cases(real_source: TableScoreSource, per_tool: int) -> None:
    sets = generate_scene_sets(real_source, per_tool=per_tool, seed=0)
    assert len(sets) == per_tool * 6
    assert [s.tool for s in sets] == [tool for tool in TOOLS for _ in range(per_tool)]
    assert len({s.name for s in sets}) == len(sets)
    names = set(real_source.names)
    for scene in sets:
        assert scene.domain == TOOL_DOMAINS[scene.tool]
        assert len(scene.objects) == 10
        assert len(set(scene.objects)) == 10
        assert set(scene.objects) <= names
        part, handle = scene.truth
        assert part != handle
        assert part in scene.objects
        assert handle in scene.objects
        assert is_attachable(real_source.features(part), real_source.features(handle))


def test_generated_truth_position_varies(real_source: TableScoreSource) -> None:
    sets = generate_scene_sets(real_source, per_tool=10, seed=0)
    assert len({s.objects.index(s.truth[0]) for s in sets}) > 1


def test_generate_on_the_embedded_table() -> None:
    source = TableScoreSource(DEFAULT_SCORES)
    sets = generate_scene_sets(source, per_tool=2, seed=1)
    assert len(sets) == 12
    for scene in sets:
        assert sorted(scene.objects) == sorted(source.names)
        assert is_attachable(*(source.features(n) for n in scene.truth))


def test_write_and_find_round_trip(tmp_path: Path) -> None:
    scene = SceneSet("flip_00", "flip", "cooking", ("a", "b", "c"), ("a", "c"))
    path = write_scene_set(scene, tmp_path, write_atomic)
    assert path == tmp_path / "flip" / "flip_00.json"
    (found,) = find_scene_sets(tmp_path)
    assert (found.name, found.tool, found.domain) == ("flip_00", "flip", "cooking")
    assert (found.objects, found.truth) == (scene.objects, scene.truth)
    assert found.source == str(path)


def _task(real_task_files: dict[str, tuple[Path, Path]], tool: str) -> Task:
    domain_file, problem_file = real_task_files[tool]
    domain = parse_domain(domain_file)
    return ground(domain, parse_problem(problem_file, domain))


def test_a_manifest_for_another_tool_is_refused(
    shared_data: Path, real_task_files: dict[str, tuple[Path, Path]]
) -> None:
    scene = load_scene_set(shared_data / "examples" / "flip_example.json")
    task = _task(real_task_files, "screw")
    expected = f"{scene.source}: tool: 'flip', but the task t.pddl builds hit, screw"
    with pytest.raises(ScoreError, match=re.escape(expected)):
        check_scene_for_task(scene, task, "the task t.pddl")
    check_scene_for_task(scene, _task(real_task_files, "flip"))


@pytest.mark.parametrize("count", [9, 11])
def test_a_manifest_with_another_object_count_is_refused(
    tmp_path: Path, real_task_files: dict[str, tuple[Path, Path]], count: int
) -> None:
    names = [f"thing{i}" for i in range(count)]
    data = {**VALID, "objects": names, "truth": {"action_part": names[0], "handle": names[1]}}
    scene = load_scene_set(write_json(tmp_path, data, "sets.json"))
    expected = f"sets.json: objects: {count} objects, the flip task takes 10 (obj0 .. obj9)"
    with pytest.raises(ScoreError, match=re.escape(expected)):
        check_scene_for_task(scene, _task(real_task_files, "flip"))


def test_a_manifest_naming_an_object_the_tables_lack_names_the_field(tmp_path: Path) -> None:
    scores = TableScoreSource(DEFAULT_SCORES)
    names = [*scores.names[:3], "unicorn"]
    data = {**VALID, "objects": names, "truth": {"action_part": names[0], "handle": names[1]}}
    scene = load_scene_set(write_json(tmp_path, data))
    with pytest.raises(
        ScoreError, match=r"case\.json: objects\[3\]: .*no row for object 'unicorn'"
    ):
        check_scene_scores(scene, scores)


def test_a_manifest_with_a_bad_byte_names_the_file_and_byte_offset(tmp_path: Path) -> None:
    path = tmp_path / "case.json"
    text = json.dumps(VALID).encode()
    at = text.index(b"flip")
    path.write_bytes(text[:at] + b"\xc0" + text[at:])
    with pytest.raises(
        ScoreError, match=rf"case\.json: not UTF-8 text: byte 0xc0 at byte offset {at}"
    ):
        load_scene_set(path)
    path.write_bytes(b"\xef\xbb\xbf" + text)
    assert load_scene_set(path).tool == "flip"
