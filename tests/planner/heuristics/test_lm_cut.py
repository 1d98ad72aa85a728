"""Exact LM-cut values on hand-built tasks."""

from __future__ import annotations

import math

from toolsmith.planner.heuristics.lm_cut import LMCutHeuristic
from toolsmith.planner.heuristics.relaxation import HMaxHeuristic
from toolsmith.planner.node import SearchNode
from toolsmith.planner.task import Operator, Task, mask_of


def op(name: str, pre: tuple[int, ...], add: tuple[int, ...], cost: float = 1.0) -> Operator:
    return Operator(name, (), pre, (), add, (), cost)


def diamond() -> Task:
    """p -> s -> {q, r} -> g; h* = 4 while h_max = 3."""
    operators = (
        op("make-s", (0,), (1,)),
        op("make-q", (1,), (2,)),
        op("make-r", (1,), (3,)),
        op("make-g", (2, 3), (4,)),
    )
    return Task("diamond", ("p", "s", "q", "r", "g"), frozenset({0}), frozenset({4}), operators)


def two_goals() -> Task:
    """Goals a (cost 2) and b (cost 3), or both at once for 4: cuts {b, ab} then {a, ab}."""
    operators = (op("a", (0,), (1,), 2.0), op("b", (0,), (2,), 3.0), op("ab", (0,), (1, 2), 4.0))
    return Task("two", ("p", "a", "b"), frozenset({0}), frozenset({1, 2}), operators)


def test_diamond_equals_optimal_cost() -> None:
    task = diamond()
    root = SearchNode(task.initial_state)
    assert LMCutHeuristic(task)(root) == 4.0
    assert HMaxHeuristic(task)(root) == 3.0


def test_overlapping_cuts_with_costs() -> None:
    task = two_goals()
    assert LMCutHeuristic(task)(SearchNode(task.initial_state)) == 4.0


def test_precondition_free_operators() -> None:
    operators = (op("free", (), (0,), 2.0), op("finish", (0,), (1,), 1.0))
    task = Task("free", ("a", "g"), frozenset(), frozenset({1}), operators)
    assert LMCutHeuristic(task)(SearchNode(task.initial_state)) == 3.0


def test_zero_cost_operators_are_never_cut() -> None:
    operators = (op("zero", (0,), (1,), 0.0), op("one", (1,), (2,), 1.0), op("z2", (2,), (3,), 0.0))
    task = Task("zero", ("a", "b", "c", "g"), frozenset({0}), frozenset({3}), operators)
    assert LMCutHeuristic(task)(SearchNode(task.initial_state)) == 1.0


def test_goal_state_and_empty_goal_are_zero() -> None:
    task = diamond()
    assert LMCutHeuristic(task)(SearchNode(mask_of((4,)))) == 0.0
    empty = Task("empty", ("p",), frozenset(), frozenset(), ())
    assert LMCutHeuristic(empty)(SearchNode(0)) == 0.0


def test_dead_end_and_disabled_operators() -> None:
    task = diamond()
    assert LMCutHeuristic(task, frozenset({1}))(SearchNode(task.initial_state)) == math.inf
    assert LMCutHeuristic(task)(SearchNode(0)) == math.inf
    assert LMCutHeuristic(two_goals(), frozenset({2}))(SearchNode(mask_of((0,)))) == 5.0
