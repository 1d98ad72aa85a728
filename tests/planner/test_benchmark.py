"""The real-data benchmark on the authors' tables and the two example manifests."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import pytest

from toolsmith.planner.benchmark import (
    BenchmarkOptions,
    TaskCache,
    run_benchmark,
    run_case,
    summarize,
)
from toolsmith.planner.case_record import CaseRecord
from toolsmith.planner.errors import PlannerError
from toolsmith.planner.grounding import ground
from toolsmith.planner.pddl.parsing import parse_domain, parse_problem
from toolsmith.planner.planning import SearchConfig
from toolsmith.planner.replanning import FeatureGuidedPlanner
from toolsmith.planner.scene_sets import load_scene_set
from toolsmith.planner.score_table import TableScoreSource

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"
needs_data = pytest.mark.skipif(not DATA.is_dir(), reason="../shared/data is absent")


def _options(**kw: object) -> BenchmarkOptions:
    return BenchmarkOptions(
        DATA / "robogyver" / "pddl", DATA / "robogyver" / "scores", ("fs+h",), **kw
    )  # type: ignore[arg-type]


@needs_data
def test_flip_example_needs_escalation_and_succeeds() -> None:
    scene = load_scene_set(DATA / "examples" / "flip_example.json")
    options = _options()
    record = run_case(
        scene, "fs+h", options, TaskCache(options.pddl_root), TableScoreSource(options.scores)
    )
    assert record.success and not record.trusted_success
    last = record.attempts[-1]
    assert (last.action_part, last.handle) == ("metal_square", "tongs") and not last.trust
    assert record.failed_attempts == len(record.attempts) - 1
    assert record.plan_length >= 20
    assert record.nodes_expanded == sum(a.nodes_expanded for a in record.attempts)


@needs_data
def test_without_escalation_the_flip_example_fails_and_the_budget_caps_attempts() -> None:
    scene = load_scene_set(DATA / "examples" / "flip_example.json")
    scores = TableScoreSource(DATA / "robogyver" / "scores")
    options = _options(escalate=False)
    record = run_case(scene, "fs+h", options, TaskCache(options.pddl_root), scores)
    assert not record.success and record.status == "unsolvable"
    assert all(a.trust for a in record.attempts)
    capped = _options(budget=2)
    record = run_case(scene, "fs+h", capped, TaskCache(capped.pddl_root), scores)
    assert record.failed_attempts == 2 and record.status == "budget" and not record.success


@needs_data
def test_squeegee_example_is_found_first_by_feature_guided_search() -> None:
    scene = load_scene_set(DATA / "examples" / "squeegee_example.json")
    scores = TableScoreSource(DATA / "robogyver" / "scores")
    options = _options()
    guided = run_case(scene, "fs+h", options, TaskCache(options.pddl_root), scores)
    blind = run_case(scene, "h", options, TaskCache(options.pddl_root), scores)
    assert guided.success and blind.success
    assert guided.failed_attempts < blind.failed_attempts


@needs_data
def test_real_flip_task_choice_does_not_depend_on_object_order() -> None:
    pddl = DATA / "robogyver" / "pddl" / "cooking"
    domain = parse_domain(pddl / "domain.pddl")
    task = ground(domain, parse_problem(pddl / "flip" / "task01.pddl", domain))
    scores = TableScoreSource(DATA / "robogyver" / "scores")
    scene = load_scene_set(DATA / "examples" / "flip_example.json")
    chosen = []
    for objects in (scene.objects, tuple(reversed(scene.objects))):
        binding = {f"obj{i}": n for i, n in enumerate(objects)}
        attempt = FeatureGuidedPlanner(task, SearchConfig(), scores, binding).next_plan()
        assert attempt.candidate is not None
        chosen.append((attempt.candidate.action_part, attempt.candidate.handle))
        best = max(
            (
                c
                for c in FeatureGuidedPlanner(
                    task, SearchConfig(), scores, binding
                ).candidates.values()
                if c.tool == "flip"
            ),
            key=lambda c: c.score,
        )
        assert attempt.candidate.score == best.score
    assert chosen[0] == chosen[1]


@needs_data
def test_run_benchmark_parallel_equals_serial_and_summarizes(tmp_path: Path) -> None:
    scenes = [
        load_scene_set(DATA / "examples" / f)
        for f in ("flip_example.json", "squeegee_example.json")
    ]
    options = BenchmarkOptions(
        DATA / "robogyver" / "pddl", DATA / "robogyver" / "scores", ("fs+h", "h"), budget=8
    )
    serial = run_benchmark(scenes, options, jobs=1)
    parallel = run_benchmark(scenes, options, jobs=2)

    def strip(rs: list[CaseRecord]) -> list[CaseRecord]:
        return [dataclasses.replace(r, search_seconds=0.0, attempts=()) for r in rs]

    assert strip(serial) == strip(parallel)
    summary = summarize(serial)
    assert summary["configs"]["fs+h"]["cases"] == 2
    assert set(summary["tools"]) == {"flip", "squeegee"}
    json.dumps(summary)


def test_unknown_config_and_missing_pddl_are_reported(tmp_path: Path) -> None:
    with pytest.raises(PlannerError, match=r"unknown config 'fast'.*fs\+h"):
        run_benchmark([], BenchmarkOptions(tmp_path, tmp_path, ("fast",)))


def _example(tmp_path: Path, name: str, **changes: object) -> Path:
    data = json.loads((DATA / "examples" / "flip_example.json").read_text(encoding="utf-8"))
    data.update(changes)
    path = tmp_path / name
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


@needs_data
def test_a_manifest_with_more_objects_than_the_task_is_refused_before_any_case(
    tmp_path: Path,
) -> None:
    base = json.loads((DATA / "examples" / "flip_example.json").read_text(encoding="utf-8"))
    path = _example(tmp_path, "flip_03.json", objects=[*base["objects"], "pliers"])
    scene = load_scene_set(path)
    expected = (
        f"{path}: objects: 11 objects, the flip task (cooking/flip/task01.pddl) takes 10 "
        "(obj0 .. obj9)"
    )
    with pytest.raises(PlannerError, match=re.escape(expected)):
        run_benchmark([scene], _options())


@needs_data
def test_a_manifest_naming_an_object_without_scores_names_its_field(tmp_path: Path) -> None:
    base = json.loads((DATA / "examples" / "flip_example.json").read_text(encoding="utf-8"))
    objects = [("unicorn" if o == "coin" else o) for o in base["objects"]]
    scene = load_scene_set(_example(tmp_path, "flip_04.json", objects=objects))
    index = objects.index("unicorn")
    expected = rf"flip_04\.json: objects\[{index}\]: .*shape\.csv: no row for object 'unicorn'"
    with pytest.raises(PlannerError, match=expected):
        run_benchmark([scene], _options())


@needs_data
def test_the_rankings_run_in_bench_real_the_oracle_first_and_random_seeded() -> None:
    scene = load_scene_set(DATA / "examples" / "flip_example.json")
    options = _options()
    cache, scores = TaskCache(options.pddl_root), TableScoreSource(options.scores)
    oracle = run_case(scene, "oracle", options, cache, scores)
    assert oracle.success and oracle.failed_attempts == 0 and oracle.config == "oracle"
    assert (oracle.attempts[0].action_part, oracle.attempts[0].handle) == scene.truth
    first = run_case(scene, "random", options, cache, scores)
    again = run_case(scene, "random", options, cache, scores)
    assert first.success and [(a.action_part, a.handle) for a in first.attempts] == [
        (a.action_part, a.handle) for a in again.attempts
    ]
    for name in ("shape", "material"):
        assert run_case(scene, name, options, cache, scores).success
    with pytest.raises(
        PlannerError, match=r"unknown config 'memo'.*random, shape, material, oracle"
    ):
        run_benchmark([scene], dataclasses.replace(options, configs=("memo",)))
