"""The blind heuristic: zero at the goal, else the cheapest enabled operator."""

from __future__ import annotations

import math

from toolsmith.planner.heuristics.blind import BlindHeuristic
from toolsmith.planner.node import SearchNode
from toolsmith.planner.task import Operator, Task, mask_of


def two_operator_task() -> Task:
    operators = (
        Operator("cheap", (), (0,), (), (1,), (), 2.0),
        Operator("dear", (), (), (), (1,), (), 3.0),
    )
    return Task(
        "blind", ("a", "g", "bad"), frozenset({0}), frozenset({1}), operators, frozenset({2})
    )


def test_goal_state_is_zero() -> None:
    assert BlindHeuristic(two_operator_task())(SearchNode(mask_of((1,)))) == 0.0


def test_non_goal_state_costs_the_cheapest_operator() -> None:
    task = two_operator_task()
    assert BlindHeuristic(task)(SearchNode(task.initial_state)) == 2.0
    # A violated negative goal makes the state a non-goal one.
    assert BlindHeuristic(task)(SearchNode(mask_of((1, 2)))) == 2.0


def test_disabled_operators_are_left_out() -> None:
    task = two_operator_task()
    assert BlindHeuristic(task, frozenset({0}))(SearchNode(task.initial_state)) == 3.0
    assert BlindHeuristic(task, frozenset({0, 1}))(SearchNode(task.initial_state)) == math.inf
