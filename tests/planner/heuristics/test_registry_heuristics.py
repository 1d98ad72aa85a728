"""The heuristic registry: every name builds a working heuristic, unknown names fail clearly."""

from __future__ import annotations

import pytest

from toolsmith.planner.errors import PlannerError
from toolsmith.planner.heuristics import HEURISTICS, make_heuristic
from toolsmith.planner.node import SearchNode
from toolsmith.planner.task import Operator, Task


def chain_task() -> Task:
    operators = (
        Operator("first", (), (0,), (), (1,), (0,)),
        Operator("second", (), (1,), (), (2,), ()),
    )
    return Task("chain", ("a", "b", "g"), frozenset({0}), frozenset({2}), operators)


def test_registry_names() -> None:
    assert set(HEURISTICS) == {"blind", "hmax", "hadd", "ff", "lmcount", "lmcut"}


@pytest.mark.parametrize(
    ("name", "expected"),
    [("blind", 1.0), ("hmax", 2.0), ("hadd", 2.0), ("ff", 2.0), ("lmcount", 2.0), ("lmcut", 2.0)],
)
def test_every_heuristic_evaluates_the_root(name: str, expected: float) -> None:
    task = chain_task()
    heuristic = make_heuristic(name, task)
    assert heuristic(SearchNode(task.initial_state)) == expected


@pytest.mark.parametrize("name", sorted(HEURISTICS))
def test_every_heuristic_is_zero_at_the_goal(name: str) -> None:
    task = chain_task()
    heuristic = make_heuristic(name, task, frozenset())
    root = SearchNode(task.initial_state)
    heuristic(root)
    middle = SearchNode(task.operators[0].apply(root.state), parent=root, op=0)
    heuristic(middle)
    goal = SearchNode(task.operators[1].apply(middle.state), parent=middle, op=1)
    assert heuristic(goal) == 0.0


def test_unknown_name_lists_the_valid_ones() -> None:
    with pytest.raises(PlannerError, match=r"unknown heuristic 'hff' \(known: blind, ff, hadd, "):
        make_heuristic("hff", chain_task())
