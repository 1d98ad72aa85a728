"""Exact h_max, h_add and h_FF values on hand-built tasks, and FF's helpful actions."""

from __future__ import annotations

import math

import pytest

from toolsmith.planner.heuristics.relaxation import (
    FFHeuristic,
    HAddHeuristic,
    HMaxHeuristic,
    RelaxedExploration,
)
from toolsmith.planner.node import SearchNode
from toolsmith.planner.task import Operator, Task, mask_of

# Facts of the diamond task: p holds initially, s feeds both q and r, and q, r give g.
P, S, Q, R, G = range(5)


def op(
    name: str,
    pre: tuple[int, ...],
    add: tuple[int, ...],
    delete: tuple[int, ...] = (),
    cost: float = 1.0,
    neg: tuple[int, ...] = (),
) -> Operator:
    return Operator(name, (), pre, neg, add, delete, cost)


def diamond() -> Task:
    """h_max = 3, h_add = 5 (s counted twice), h_FF = 4 = h*."""
    operators = (
        op("make-s", (P,), (S,)),
        op("make-q", (S,), (Q,)),
        op("make-r", (S,), (R,)),
        op("make-g", (Q, R), (G,), delete=(Q,)),
    )
    return Task("diamond", ("p", "s", "q", "r", "g"), frozenset({P}), frozenset({G}), operators)


def node(state: int) -> SearchNode:
    return SearchNode(state)


@pytest.mark.parametrize(("factory", "expected"), [(HMaxHeuristic, 3.0), (HAddHeuristic, 5.0)])
def test_diamond_values_differ(factory: type, expected: float) -> None:
    task = diamond()
    assert factory(task)(node(task.initial_state)) == expected


def test_ff_counts_a_shared_supporter_once() -> None:
    task = diamond()
    assert FFHeuristic(task)(node(task.initial_state)) == 4.0


@pytest.mark.parametrize("factory", [HMaxHeuristic, HAddHeuristic, FFHeuristic])
def test_goal_state_is_zero(factory: type) -> None:
    task = diamond()
    assert factory(task)(node(mask_of((P, G)))) == 0.0


@pytest.mark.parametrize("factory", [HMaxHeuristic, HAddHeuristic, FFHeuristic])
def test_disabled_operator_makes_goal_unreachable(factory: type) -> None:
    task = diamond()
    assert factory(task, frozenset({2}))(node(task.initial_state)) == math.inf
    assert factory(task, frozenset({3}))(node(task.initial_state)) == math.inf


@pytest.mark.parametrize("factory", [HMaxHeuristic, HAddHeuristic, FFHeuristic])
def test_goal_without_achiever_is_a_dead_end(factory: type) -> None:
    task = Task("dead", ("a", "b"), frozenset({0}), frozenset({1}), (op("loop", (0,), (0,)),))
    assert factory(task)(node(task.initial_state)) == math.inf


def test_costs_and_precondition_free_operators() -> None:
    # a comes free of preconditions at cost 2 or via b (cost 1 + 3); g needs a and b.
    operators = (
        op("get-a", (), (0,), cost=2.0),
        op("get-b", (), (1,), cost=1.0),
        op("b-to-a", (1,), (0,), cost=3.0),
        op("finish", (0, 1), (2,), cost=0.5),
    )
    task = Task("costs", ("a", "b", "g"), frozenset(), frozenset({2}), operators)
    root = node(task.initial_state)
    assert HMaxHeuristic(task)(root) == 2.5
    assert HAddHeuristic(task)(root) == 3.5
    assert FFHeuristic(task)(root) == 3.5


def test_negative_preconditions_are_ignored() -> None:
    # make-g needs "not blocked", and blocked holds: the relaxation still counts one step.
    operators = (op("make-g", (0,), (2,), neg=(1,)),)
    task = Task("neg", ("a", "blocked", "g"), frozenset({0, 1}), frozenset({2}), operators)
    assert HMaxHeuristic(task)(node(task.initial_state)) == 1.0


def test_helpful_actions_are_the_applicable_relaxed_plan_operators() -> None:
    task = diamond()
    ff = FFHeuristic(task)
    root = task.initial_state
    assert ff(node(root)) == 4.0
    assert ff.helpful_actions(root) == frozenset({0})
    # A state never evaluated: its relaxed plan is computed on demand.
    after_s = mask_of((P, S))
    assert ff.helpful_actions(after_s) == frozenset({1, 2})
    assert ff.helpful_actions(mask_of((P,))) == frozenset({0})


def test_helpful_actions_of_a_dead_end_are_empty() -> None:
    task = diamond()
    assert FFHeuristic(task, frozenset({0})).helpful_actions(task.initial_state) == frozenset()


def test_goal_reachable_honours_exclusions() -> None:
    core = RelaxedExploration(diamond())
    state = mask_of((P,))
    assert core.goal_reachable(state)
    assert not core.goal_reachable(state, {1})
    assert core.goal_reachable(mask_of((Q, R)), {0, 1, 2})


def test_relaxed_plan_and_supporters() -> None:
    core = RelaxedExploration(diamond())
    distance, supporter = core.explore(mask_of((P,)), additive=True)
    assert distance[:5] == [0.0, 1.0, 2.0, 2.0, 5.0]
    assert supporter == [-1, 0, 1, 2, 3]
    assert core.relaxed_plan(supporter) == frozenset({0, 1, 2, 3})
