"""Agreement with pyperplan 2.1's h_max, h_add and landmark heuristic on the same tasks."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from toolsmith.planner.heuristics.landmarks import LandmarkCountHeuristic
from toolsmith.planner.heuristics.relaxation import HAddHeuristic, HMaxHeuristic
from toolsmith.planner.node import SearchNode
from toolsmith.planner.task import Operator, Task

pyperplan_task = pytest.importorskip("pyperplan.task")
pyperplan_landmarks = pytest.importorskip("pyperplan.heuristics.landmarks")
pyperplan_relaxation = pytest.importorskip("pyperplan.heuristics.relaxation")
pyperplan_space = pytest.importorskip("pyperplan.search.searchspace")

DOMAIN = """
(define (domain gripper-typed)
  (:requirements :strips :typing)
  (:types room ball gripper)
  (:predicates (at-robby ?r - room) (at ?b - ball ?r - room)
               (free ?g - gripper) (carry ?b - ball ?g - gripper))
  (:action move
    :parameters (?from ?to - room)
    :precondition (at-robby ?from)
    :effect (and (at-robby ?to) (not (at-robby ?from))))
  (:action pick
    :parameters (?b - ball ?r - room ?g - gripper)
    :precondition (and (at ?b ?r) (at-robby ?r) (free ?g))
    :effect (and (carry ?b ?g) (not (at ?b ?r)) (not (free ?g))))
  (:action drop
    :parameters (?b - ball ?r - room ?g - gripper)
    :precondition (and (carry ?b ?g) (at-robby ?r))
    :effect (and (at ?b ?r) (free ?g) (not (carry ?b ?g)))))
"""

PROBLEM = """
(define (problem two-balls)
  (:domain gripper-typed)
  (:objects rooma roomb - room b1 b2 - ball left right - gripper)
  (:init (at-robby rooma) (at b1 rooma) (at b2 rooma) (free left) (free right))
  (:goal (and (at b1 roomb) (at b2 roomb))))
"""

PLAN = (
    "(pick b1 rooma left)",
    "(move rooma roomb)",
    "(drop b1 roomb left)",
    "(move roomb rooma)",
    "(pick b2 rooma right)",
    "(move rooma roomb)",
    "(drop b2 roomb right)",
)


def to_pyperplan(task: Task) -> Any:
    """Return ``task`` as a unit-cost pyperplan task (negative conditions dropped)."""
    name = task.facts.__getitem__
    operators = [
        pyperplan_task.Operator(
            f"({op.name} {i})", map(name, op.pre), map(name, op.add), map(name, op.delete)
        )
        for i, op in enumerate(task.operators)
    ]
    return pyperplan_task.Task(
        task.name,
        set(task.facts),
        frozenset(map(name, task.init)),
        frozenset(map(name, task.goals)),
        operators,
    )


def unit_cost(task: Task) -> Task:
    operators = tuple(
        Operator(op.name, op.args, op.pre, op.neg, op.add, op.delete, 1.0) for op in task.operators
    )
    return Task(task.name, task.facts, task.init, task.goals, operators, task.goals_false)


def pyperplan_chain(theirs: Any, nodes: list[SearchNode], task: Task) -> list[Any]:
    """Mirror a chain of our search nodes as pyperplan search nodes."""
    chain = [pyperplan_space.make_root_node(theirs.initial_state)]
    for node in nodes[1:]:
        assert node.op is not None
        action = theirs.operators[node.op]
        chain.append(
            pyperplan_space.make_child_node(chain[-1], action, frozenset(task.describe(node.state)))
        )
    return chain


def test_values_match_on_random_tasks(
    random_tasks: list[Task], state_space: Callable[[Task], Any]
) -> None:
    compared = 0
    for original in random_tasks:
        task = unit_cost(original)
        theirs = to_pyperplan(task)
        if HMaxHeuristic(task)(SearchNode(task.initial_state)) == float("inf"):
            continue  # pyperplan's landmarks are meaningless on a relaxed-unsolvable task
        ours_lm, their_lm = (
            LandmarkCountHeuristic(task),
            pyperplan_landmarks.LandmarkHeuristic(theirs),
        )
        assert {task.facts[f] for f in ours_lm.landmarks} == their_lm.landmarks
        pairs = [
            (HMaxHeuristic(task), pyperplan_relaxation.hMaxHeuristic(theirs)),
            (HAddHeuristic(task), pyperplan_relaxation.hAddHeuristic(theirs)),
        ]
        space = state_space(task)
        for state in space.parent:
            nodes = space.chain(state)
            for ours, mirrored in zip(nodes, pyperplan_chain(theirs, nodes, task), strict=True):
                assert ours_lm(ours) == pytest.approx(their_lm(mirrored))
            for mine, their in pairs:
                assert mine(nodes[-1]) == pytest.approx(their(mirrored))
            compared += 1
    assert compared > 500


def test_landmark_count_matches_on_grounded_pddl(tmp_path: Path) -> None:
    parsing = pytest.importorskip("toolsmith.planner.pddl.parsing")
    grounding = pytest.importorskip("toolsmith.planner.grounding")
    planner = pytest.importorskip("pyperplan.planner")
    (tmp_path / "domain.pddl").write_text(DOMAIN)
    (tmp_path / "problem.pddl").write_text(PROBLEM)
    domain = parsing.parse_domain(tmp_path / "domain.pddl")
    task = grounding.ground(domain, parsing.parse_problem(tmp_path / "problem.pddl", domain))
    theirs = planner._ground(
        planner._parse(str(tmp_path / "domain.pddl"), str(tmp_path / "problem.pddl"))
    )
    ours, their = LandmarkCountHeuristic(task), pyperplan_landmarks.LandmarkHeuristic(theirs)
    assert {task.facts[f] for f in ours.landmarks} == their.landmarks
    by_label = {op.label: i for i, op in enumerate(task.operators)}
    their_ops = {op.name: op for op in theirs.operators}
    node = SearchNode(task.initial_state)
    mirrored = pyperplan_space.make_root_node(theirs.initial_state)
    values = [ours(node)]
    assert values[0] == their(mirrored) == 3.0
    for label in PLAN:
        index = by_label[label]
        node = SearchNode(task.operators[index].apply(node.state), parent=node, op=index)
        action = their_ops[label]
        mirrored = pyperplan_space.make_child_node(mirrored, action, action.apply(mirrored.state))
        values.append(ours(node))
        assert values[-1] == pytest.approx(their(mirrored)), label
    assert values == [3.0, 3.0, 2.0, 1.0, 1.0, 1.0, 1.0, 0.0]
