"""Replanning from the executive's believed state: achieved facts are kept, failures carry over."""

from __future__ import annotations

from pathlib import Path

import pytest

from toolsmith.planner.errors import ScoreError
from toolsmith.planner.feature_score import TOOLS, ObjectFeatures
from toolsmith.planner.grounding import ground
from toolsmith.planner.pddl.parsing import parse_domain, parse_problem
from toolsmith.planner.planning import PlanStatus, SearchConfig
from toolsmith.planner.replanning import FeatureGuidedPlanner
from toolsmith.planner.task import Task

DOMAIN = """
(define (domain kitchen)
  (:requirements :strips :typing :equality :negative-preconditions)
  (:types part item)
  (:predicates (has-spatula) (cracked ?i - item) (fried ?i - item))
  (:action crack :parameters (?i - item)
    :precondition (not (cracked ?i)) :effect (cracked ?i))
  (:action join-flip :parameters (?x - part ?y - part)
    :precondition (and (not (= ?x ?y)) (not (has-spatula))) :effect (has-spatula))
  (:action flip :parameters (?i - item)
    :precondition (and (has-spatula) (cracked ?i)) :effect (fried ?i)))
"""

PROBLEM = """
(define (problem eggs) (:domain kitchen)
  (:objects obj0 obj1 obj2 - part egg - item)
  (:init)
  (:goal (fried egg)))
"""


class Scores:
    def __init__(self, shape: dict[str, float]) -> None:
        self.shape = shape

    def features(self, name: str) -> ObjectFeatures:
        if name not in self.shape:
            raise ScoreError(name)
        return ObjectFeatures(
            name,
            {t: self.shape[name] for t in TOOLS},
            self.shape[name],
            {t: 0.9 for t in TOOLS},
            magnets=1,
        )


@pytest.fixture()
def task(tmp_path: Path) -> Task:
    (tmp_path / "d.pddl").write_text(DOMAIN)
    (tmp_path / "p.pddl").write_text(PROBLEM)
    domain = parse_domain(tmp_path / "d.pddl")
    return ground(domain, parse_problem(tmp_path / "p.pddl", domain))


def _planner(task: Task) -> FeatureGuidedPlanner:
    scores = Scores({"obj0": 0.9, "obj1": 0.5, "obj2": 0.1})
    return FeatureGuidedPlanner(task, SearchConfig("astar", "lmcount"), scores)


def test_a_start_state_keeps_the_facts_already_achieved(task: Task) -> None:
    planner = _planner(task)
    first = planner.next_plan()
    assert first.result.plan is not None
    assert [op.name for op in first.result.plan.operators] in (
        ["crack", "join-flip", "flip"],
        ["join-flip", "crack", "flip"],
    )
    cracked = task.operators[next(i for i, op in enumerate(task.operators) if op.name == "crack")]
    start = cracked.apply(task.initial_state)
    again = planner.next_plan(start=start)
    assert again.result.plan is not None
    assert [op.name for op in again.result.plan.operators] == ["join-flip", "flip"]
    assert again.symbols == first.symbols == ("obj0", "obj1")


def test_failures_carry_over_to_searches_from_another_start(task: Task) -> None:
    planner = _planner(task)
    first = planner.next_plan()
    assert first.op is not None
    planner.record_failure(first.op)
    cracked = next(op for op in task.operators if op.name == "crack").apply(task.initial_state)
    second = planner.next_plan(start=cracked)
    assert second.symbols is not None and second.symbols != first.symbols
    assert second.symbols[0] in ("obj0", "obj1")
    for _ in range(10):
        attempt = planner.next_plan(start=cracked)
        if attempt.op is None:
            break
        planner.record_failure(attempt.op)
    assert planner.next_plan(start=cracked).result.status is PlanStatus.UNSOLVABLE


def test_the_initial_state_as_start_is_the_plain_search(task: Task) -> None:
    a, b = _planner(task), _planner(task)
    plain, rooted = a.next_plan(), b.next_plan(start=task.initial_state)
    assert plain.result.plan is not None and rooted.result.plan is not None
    assert plain.result.plan.indices == rooted.result.plan.indices
    assert plain.result.expanded == rooted.result.expanded
