"""Tests of planner.planning: every search x heuristic on small tasks, plan replay, configs."""

from __future__ import annotations

import re
from collections import deque
from pathlib import Path

import pytest

from toolsmith.planner.errors import PlannerError
from toolsmith.planner.grounding import ground
from toolsmith.planner.heuristics import HEURISTICS, make_heuristic
from toolsmith.planner.pddl.parsing import parse_domain, parse_problem
from toolsmith.planner.planning import (
    SEARCHES,
    Plan,
    PlanResult,
    PlanStatus,
    SearchConfig,
    run_search,
    validate_plan,
)
from toolsmith.planner.search.space import SearchSpace
from toolsmith.planner.task import Task

REQUIREMENTS = "(:requirements :strips :typing :negative-preconditions :equality)"

FERRY = (
    f"""
(define (domain ferry)
  {REQUIREMENTS}
  (:types place truck box)
  (:predicates (at ?t - truck ?p - place) (road ?a - place ?b - place)
               (lies ?b - box ?p - place) (loaded ?b - box ?t - truck))
  (:action drive
    :parameters (?t - truck ?a - place ?b - place)
    :precondition (and (at ?t ?a) (road ?a ?b))
    :effect (and (at ?t ?b) (not (at ?t ?a))))
  (:action load
    :parameters (?b - box ?t - truck ?p - place)
    :precondition (and (at ?t ?p) (lies ?b ?p))
    :effect (and (loaded ?b ?t) (not (lies ?b ?p))))
  (:action unload
    :parameters (?b - box ?t - truck ?p - place)
    :precondition (and (at ?t ?p) (loaded ?b ?t))
    :effect (and (lies ?b ?p) (not (loaded ?b ?t)))))
""",
    """
(define (problem ferry1) (:domain ferry)
  (:objects l1 l2 l3 - place tr - truck b1 b2 - box)
  (:init (at tr l2) (lies b1 l1) (lies b2 l3)
         (road l1 l2) (road l2 l1) (road l2 l3) (road l3 l2))
  (:goal (and (lies b1 l3) (lies b2 l1))))
""",
)
"""Two boxes to swap ends of a three-place line: 9 steps."""

LAMPS = (
    f"""
(define (domain lamps)
  {REQUIREMENTS}
  (:types lamp)
  (:predicates (on ?l - lamp) (seen ?l - lamp) (busy))
  (:action switch-on
    :parameters (?l - lamp)
    :precondition (and (not (on ?l)) (not (busy)))
    :effect (and (on ?l) (busy)))
  (:action switch-off
    :parameters (?l - lamp)
    :precondition (on ?l)
    :effect (and (not (on ?l)) (not (busy))))
  (:action look
    :parameters (?l - lamp)
    :precondition (on ?l)
    :effect (seen ?l)))
""",
    """
(define (problem lamps1) (:domain lamps)
  (:objects l1 l2 - lamp)
  (:init)
  (:goal (and (seen l1) (seen l2) (not (on l1)) (not (on l2)))))
""",
)
"""One lamp on at a time, both seen, both off at the end (negative goals): 6 steps."""

TOOL = (
    f"""
(define (domain tool)
  {REQUIREMENTS}
  (:types part food place)
  (:predicates (isDiff ?x - part ?y - part) (haveSpatula) (haveScoop)
               (at ?f - food ?p - place) (inPan ?f - food) (cooked ?f - food)
               (served ?f - food))
  (:action join-flip
    :parameters (?x - part ?y - part)
    :precondition (isDiff ?x ?y)
    :effect (haveSpatula))
  (:action join-scoop
    :parameters (?x - part ?y - part)
    :precondition (isDiff ?x ?y)
    :effect (haveScoop))
  (:action put
    :parameters (?f - food ?p - place)
    :precondition (at ?f ?p)
    :effect (and (inPan ?f) (not (at ?f ?p))))
  (:action flip
    :parameters (?f - food)
    :precondition (and (inPan ?f) (haveSpatula))
    :effect (cooked ?f))
  (:action serve
    :parameters (?f - food)
    :precondition (and (cooked ?f) (not (served ?f)))
    :effect (served ?f)))
""",
    """
(define (problem tool1) (:domain tool)
  (:objects obj0 obj1 obj2 - part eggs - food fridge - place)
  (:init (at eggs fridge) (isDiff obj0 obj1) (isDiff obj1 obj0) (isDiff obj0 obj2)
         (isDiff obj2 obj0) (isDiff obj1 obj2) (isDiff obj2 obj1))
  (:goal (and (served eggs))))
""",
)
"""Build a spatula from two of three parts, then cook and serve: 4 steps."""

TASKS = {"ferry": (FERRY, 9), "lamps": (LAMPS, 6), "tool": (TOOL, 4)}
ADMISSIBLE = ("blind", "hmax", "lmcount", "lmcut")


def ground_text(folder: Path, domain: str, problem: str) -> Task:
    domain_file = folder / "domain.pddl"
    problem_file = folder / "problem.pddl"
    domain_file.write_text(domain, encoding="utf-8")
    problem_file.write_text(problem, encoding="utf-8")
    parsed = parse_domain(domain_file)
    return ground(parsed, parse_problem(problem_file, parsed))


def optimal_length(task: Task) -> int | None:
    """Return the length of a shortest plan by breadth-first search, or ``None``."""
    depth = {task.initial_state: 0}
    queue = deque([task.initial_state])
    while queue:
        state = queue.popleft()
        if task.is_goal(state):
            return depth[state]
        for op in task.operators:
            if op.applicable(state):
                succ = op.apply(state)
                if succ not in depth:
                    depth[succ] = depth[state] + 1
                    queue.append(succ)
    return None


def solve(task: Task, search: str, heuristic: str, **options: object) -> PlanResult:
    config = SearchConfig(search, heuristic, use_phi=False, **options)  # type: ignore[arg-type]
    return run_search(SearchSpace(task), make_heuristic(config.heuristic_name, task), config)


@pytest.fixture(scope="module")
def tasks(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Task]:
    grounded = {}
    for name, ((domain, problem), _) in TASKS.items():
        grounded[name] = ground_text(tmp_path_factory.mktemp(name), domain, problem)
    return grounded


@pytest.mark.parametrize("name", list(TASKS))
def test_small_tasks_have_the_expected_optimum(tasks: dict[str, Task], name: str) -> None:
    assert optimal_length(tasks[name]) == TASKS[name][1]


@pytest.mark.parametrize("heuristic", list(HEURISTICS))
@pytest.mark.parametrize("search", SEARCHES)
@pytest.mark.parametrize("name", list(TASKS))
def test_every_search_and_heuristic_solves_small_tasks(
    tasks: dict[str, Task], name: str, search: str, heuristic: str
) -> None:
    task = tasks[name]
    result = solve(task, search, heuristic, weight=2.0)
    assert result.status is PlanStatus.SOLVED
    plan = result.plan
    assert plan is not None
    validate_plan(task, plan.operators)
    assert plan.operators == tuple(task.operators[i] for i in plan.indices)
    assert plan.cost == len(plan) == len(plan.steps)
    assert plan.phi == 0.0
    optimum = TASKS[name][1]
    assert len(plan) >= optimum
    if (heuristic in ADMISSIBLE and search == "astar") or search == "ucs":
        assert len(plan) == optimum
    assert result.expanded >= 1
    if search != "ehc":  # EHC re-expands the start of each breadth-first improvement step
        assert result.generated >= result.expanded
    assert result.evaluated >= 1
    assert result.seconds >= 0


def test_registries_list_the_expected_names() -> None:
    assert SEARCHES == ("astar", "wastar", "gbfs", "ehc", "ucs")
    assert set(HEURISTICS) == {"blind", "hmax", "hadd", "ff", "lmcount", "lmcut"}


def test_tool_plan_builds_the_spatula_first(tasks: dict[str, Task]) -> None:
    result = solve(tasks["tool"], "astar", "lmcut")
    assert result.plan is not None
    steps = result.plan.steps
    joins = [i for i, step in enumerate(steps) if step.startswith("(join-flip ")]
    assert len(joins) == 1
    assert [s for s in steps if not s.startswith("(join")] == [
        "(put eggs fridge)",
        "(flip eggs)",
        "(serve eggs)",
    ]
    assert joins[0] < steps.index("(flip eggs)")
    assert not any(op.name == "join-scoop" for op in tasks["tool"].operators)


def test_validate_plan_refuses_an_inapplicable_step(tasks: dict[str, Task]) -> None:
    task = tasks["lamps"]
    result = solve(task, "astar", "lmcut")
    assert result.plan is not None
    operators = result.plan.operators
    second = operators[1]
    with pytest.raises(
        PlannerError, match=re.escape(f"invalid plan: step 1 {second.label} is not applicable")
    ):
        validate_plan(task, operators[1:])


def test_validate_plan_refuses_a_plan_that_misses_the_goal(tasks: dict[str, Task]) -> None:
    task = tasks["lamps"]
    result = solve(task, "astar", "lmcut")
    assert result.plan is not None
    with pytest.raises(PlannerError, match="the goal does not hold after the last step"):
        validate_plan(task, result.plan.operators[:-1])
    with pytest.raises(PlannerError, match="the goal does not hold"):
        validate_plan(task, ())


CONSUMED = (
    f"""
(define (domain coin)
  {REQUIREMENTS}
  (:predicates (coin) (tea) (cake))
  (:action buy-tea :parameters () :precondition (coin) :effect (and (tea) (not (coin))))
  (:action buy-cake :parameters () :precondition (coin) :effect (and (cake) (not (coin)))))
""",
    """
(define (problem coin1) (:domain coin)
  (:init (coin))
  (:goal (and (tea) (cake))))
""",
)
"""One coin, two purchases: solvable in the delete relaxation, unsolvable for real."""

UNREACHABLE = (
    CONSUMED[0],
    """
(define (problem coin2) (:domain coin)
  (:init)
  (:goal (and (tea))))
""",
)
"""No coin: the goal is unreachable even in the relaxation."""


@pytest.mark.parametrize("heuristic", list(HEURISTICS))
@pytest.mark.parametrize("search", SEARCHES)
def test_unsolvable_task(tmp_path: Path, search: str, heuristic: str) -> None:
    for i, (domain, problem) in enumerate((CONSUMED, UNREACHABLE)):
        folder = tmp_path / str(i)
        folder.mkdir()
        task = ground_text(folder, domain, problem)
        assert optimal_length(task) is None
        result = solve(task, search, heuristic)
        assert result.status is PlanStatus.UNSOLVABLE
        assert result.plan is None


def test_time_limit_gives_timeout(tasks: dict[str, Task]) -> None:
    result = solve(tasks["ferry"], "astar", "blind", time_limit_s=1e-9)
    assert result.status is PlanStatus.TIMEOUT
    assert result.plan is None


def test_search_config_rejects_an_unknown_search() -> None:
    with pytest.raises(
        PlannerError, match=re.escape("unknown search 'dfs' (known: astar, wastar, gbfs, ehc, ucs)")
    ):
        SearchConfig(search="dfs")


def test_search_config_rejects_an_unknown_heuristic() -> None:
    known = ", ".join(HEURISTICS)
    with pytest.raises(PlannerError, match=re.escape(f"unknown heuristic 'hff' (known: {known})")):
        SearchConfig(heuristic="hff")


@pytest.mark.parametrize("weight", [0.5, 0.0, -1.0, float("nan")])
def test_search_config_rejects_a_weight_below_one(weight: float) -> None:
    with pytest.raises(PlannerError, match="weight must be >= 1"):
        SearchConfig(search="wastar", weight=weight)


@pytest.mark.parametrize("limit", [0.0, -1.0])
def test_search_config_rejects_a_non_positive_time_limit(limit: float) -> None:
    with pytest.raises(PlannerError, match="time limit must be > 0 seconds"):
        SearchConfig(time_limit_s=limit)


def test_search_config_defaults_and_ucs_heuristic() -> None:
    config = SearchConfig()
    assert (config.search, config.heuristic, config.weight) == ("astar", "lmcount", 5.0)
    assert config.heuristic_name == "lmcount"
    assert SearchConfig(search="ucs", heuristic="ff").heuristic_name == "blind"
    assert SearchConfig(search="wastar", weight=1.0).weight == 1.0


def test_make_heuristic_rejects_an_unknown_name(tasks: dict[str, Task]) -> None:
    with pytest.raises(PlannerError, match=r"unknown heuristic 'nope' \(known: blind, ff, "):
        make_heuristic("nope", tasks["tool"])


def test_plan_result_carries_a_plan_exactly_when_solved() -> None:
    with pytest.raises(ValueError):
        PlanResult(PlanStatus.SOLVED, None, 0, 0, 0, 0.0)
    with pytest.raises(ValueError):
        PlanResult(PlanStatus.UNSOLVABLE, Plan((), 0.0), 0, 0, 0, 0.0)
    with pytest.raises(ValueError):
        PlanResult(PlanStatus.TIMEOUT, Plan((), 0.0), 0, 0, 0, 0.0)


def test_plan_result_message_says_what_is_expected() -> None:
    with pytest.raises(ValueError, match="a solved result must carry a plan"):
        PlanResult(PlanStatus.SOLVED, None, 0, 0, 0, 0.0)
    with pytest.raises(ValueError, match=r"a unsolvable result must not carry a plan"):
        PlanResult(PlanStatus.UNSOLVABLE, Plan((), 0.0), 0, 0, 0, 0.0)


REAL_OPTIMA = {"hit": 11, "screw": 11, "flip": 20, "scoop": 20, "rake": 18, "squeegee": 19}


@pytest.mark.slow
@pytest.mark.parametrize("heuristic", ["lmcount", "lmcut", "hmax"])
@pytest.mark.parametrize("tool", list(REAL_OPTIMA))
def test_astar_finds_the_optimal_plan_on_the_real_tasks(
    real_task_files: dict[str, tuple[Path, Path]], tool: str, heuristic: str
) -> None:
    domain_file, problem_file = real_task_files[tool]
    domain = parse_domain(domain_file)
    task = ground(domain, parse_problem(problem_file, domain))
    result = solve(task, "astar", heuristic)
    assert result.plan is not None
    validate_plan(task, result.plan.operators)
    assert len(result.plan) == REAL_OPTIMA[tool]
    assert sum(op.name == f"join-{tool}" for op in result.plan.operators) == 1
