"""Exact landmark-count values: landmarks, uniform cost partitioning, path dependence."""

from __future__ import annotations

import math

from toolsmith.planner.heuristics.landmarks import LandmarkCountHeuristic
from toolsmith.planner.node import SearchNode
from toolsmith.planner.task import Operator, Task, mask_of

P, A, B, C, G, D = range(6)


def op(
    name: str, pre: tuple[int, ...], add: tuple[int, ...], delete: tuple[int, ...] = ()
) -> Operator:
    return Operator(name, (), pre, (), add, delete)


def shared_task() -> Task:
    """make-ab adds landmarks a and b (0.5 each); make-a, make-b add one; finish gives g.

    use-ab deletes a, and spoil deletes the goal g; neither adds a landmark.
    """
    operators = (
        op("make-ab", (P,), (A, B)),
        op("finish", (A, B), (G,)),
        op("make-a", (P,), (A,)),
        op("use-ab", (A, B), (C,), delete=(A,)),
        op("spoil", (G,), (D,), delete=(G,)),
        op("make-b", (P,), (B,)),
    )
    facts = ("p", "a", "b", "c", "g", "d")
    return Task("shared", facts, frozenset({P}), frozenset({G}), operators)


def child(parent: SearchNode, task: Task, index: int) -> SearchNode:
    assert task.operators[index].applicable(parent.state)
    state = task.operators[index].apply(parent.state)
    return SearchNode(state, parent.g + 1, parent=parent, op=index)


def test_landmarks_and_uniform_costs() -> None:
    heuristic = LandmarkCountHeuristic(shared_task())
    assert heuristic.landmarks == frozenset({A, B, G})
    assert heuristic.costs == {A: 0.5, B: 0.5, G: 1.0}


def test_root_value_and_h_data() -> None:
    task = shared_task()
    root = SearchNode(task.initial_state)
    assert LandmarkCountHeuristic(task)(root) == 2.0
    assert root.h_data == mask_of((A, B, G))


def test_reached_landmarks_stay_reached_after_deletion() -> None:
    task = shared_task()
    heuristic = LandmarkCountHeuristic(task)
    root = SearchNode(task.initial_state)
    heuristic(root)
    after_ab = child(root, task, 0)
    assert heuristic(after_ab) == 1.0
    # use-ab deletes a, but a was reached on the path: only g is left.
    after_use = child(after_ab, task, 3)
    assert heuristic(after_use) == 1.0
    after_a = child(root, task, 2)
    assert heuristic(after_a) == 1.5


def test_goal_fact_deleted_again_counts_again() -> None:
    task = shared_task()
    heuristic = LandmarkCountHeuristic(task)
    root = SearchNode(task.initial_state)
    heuristic(root)
    at_goal = child(child(root, task, 0), task, 1)
    assert heuristic(at_goal) == 0.0
    spoiled = child(at_goal, task, 4)
    assert heuristic(spoiled) == 1.0
    assert spoiled.h_data == 0


def test_unevaluated_ancestors_are_derived() -> None:
    task = shared_task()
    root = SearchNode(task.initial_state)
    after_use = child(child(root, task, 0), task, 3)
    assert LandmarkCountHeuristic(task)(after_use) == 1.0
    assert root.h_data == mask_of((A, B, G))


def test_initial_fact_is_a_landmark_when_its_achievers_are_needed() -> None:
    # As in pyperplan: q holds initially, but the only way to g also adds q, so q is a
    # landmark and takes half of that operator's cost.
    task = Task("q", ("q", "g"), frozenset({0}), frozenset({1}), (op("go", (0,), (0, 1)),))
    heuristic = LandmarkCountHeuristic(task)
    assert heuristic.landmarks == frozenset({0, 1})
    assert heuristic(SearchNode(task.initial_state)) == 0.5


def test_goal_without_achiever_deleted_is_a_dead_end() -> None:
    # g holds initially and has no achiever; x is needed too and its operator deletes g.
    task = Task("g", ("g", "x"), frozenset({0}), frozenset({0, 1}), (op("x", (0,), (1,), (0,)),))
    heuristic = LandmarkCountHeuristic(task)
    root = SearchNode(task.initial_state)
    assert heuristic(root) == 1.0
    assert heuristic(child(root, task, 0)) == math.inf


def test_disabled_achiever_makes_the_task_unsolvable() -> None:
    heuristic = LandmarkCountHeuristic(shared_task(), frozenset({1}))
    assert heuristic.landmarks == frozenset()
    assert heuristic(SearchNode(mask_of((P,)))) == math.inf


def test_disabled_operators_change_the_partition() -> None:
    task = shared_task()
    # Without make-ab every achiever adds a single landmark.
    heuristic = LandmarkCountHeuristic(task, frozenset({0}))
    assert heuristic.costs == {A: 1.0, B: 1.0, G: 1.0}
    assert heuristic(SearchNode(task.initial_state)) == 3.0
    # Without make-ab and make-b, b cannot be reached at all.
    heuristic = LandmarkCountHeuristic(task, frozenset({0, 5}))
    assert heuristic(SearchNode(task.initial_state)) == math.inf
