"""Properties on seeded random tasks, checked against a brute-force optimal-cost oracle."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import pytest

from planner.heuristics import HEURISTICS
from planner.heuristics.lm_cut import LMCutHeuristic
from planner.heuristics.relaxation import FFHeuristic, HAddHeuristic, HMaxHeuristic
from planner.node import SearchNode
from planner.task import Task, facts_of

EPS = 1e-9
ADMISSIBLE = ("blind", "hmax", "lmcount", "lmcut")


def evaluate_along_paths(task: Task, space: Any, name: str, disabled: frozenset[int]) -> dict:
    """Return state -> heuristic value, evaluating each root-to-state chain in order."""
    values = {}
    for state in space.parent:
        heuristic = HEURISTICS[name](task, disabled)
        for node in space.chain(state):
            values[node.state] = heuristic(node)
    return values


def test_admissible_heuristics_never_exceed_the_optimal_cost(
    random_tasks: list[Task], state_space: Callable[[Task], Any]
) -> None:
    for task in random_tasks:
        space = state_space(task)
        for name in ADMISSIBLE:
            values = evaluate_along_paths(task, space, name, frozenset())
            for state, value in values.items():
                assert value <= space.h_star[state] + EPS, (task.name, name, state)


def test_relaxation_orderings(random_tasks: list[Task], state_space: Callable[[Task], Any]) -> None:
    for task in random_tasks:
        hmax, hadd, ff, lmcut = (
            f(task) for f in (HMaxHeuristic, HAddHeuristic, FFHeuristic, LMCutHeuristic)
        )
        for state in state_space(task).parent:
            node = SearchNode(state)
            low, high, plan, cut = hmax(node), hadd(node), ff(node), lmcut(node)
            assert low - EPS <= cut <= plan + EPS, (task.name, state)
            assert low - EPS <= plan <= high + EPS, (task.name, state)
            assert (low == math.inf) == (high == math.inf) == (plan == math.inf)
            assert (low == math.inf) == (cut == math.inf)


def without(task: Task, disabled: frozenset[int]) -> Task:
    kept = tuple(op for i, op in enumerate(task.operators) if i not in disabled)
    return Task(task.name, task.facts, task.init, task.goals, kept, task.goals_false)


@pytest.mark.parametrize("name", sorted(HEURISTICS))
def test_disabled_operators_act_as_removed(
    random_tasks: list[Task], state_space: Callable[[Task], Any], name: str
) -> None:
    for number, task in enumerate(random_tasks[:80]):
        disabled = frozenset({number % len(task.operators)})
        smaller = without(task, disabled)
        space = state_space(smaller)
        with_flag = evaluate_along_paths(task, space, name, disabled)
        removed = evaluate_along_paths(smaller, space, name, frozenset())
        assert with_flag == removed, task.name


def test_lm_cut_keeps_h_max_exact_between_rounds(
    random_tasks: list[Task], state_space: Callable[[Task], Any], monkeypatch: Any
) -> None:
    """After each incremental update, h_max and the pcf match a fresh exploration."""
    update = LMCutHeuristic._update_exploration
    sources: list[int] = []
    rounds = []

    def checked(
        self: LMCutHeuristic,
        cut: list[int],
        cost: list[float],
        h: list[float],
        pcf: list[int],
        pcf_cost: list[float],
    ) -> None:
        update(self, cut, cost, h, pcf, pcf_cost)
        fresh, _, _ = self._first_exploration(sources, cost)
        assert fresh == h
        for op, chosen in enumerate(pcf):
            if chosen >= 0:
                assert h[chosen] == pcf_cost[op] == max(h[p] for p in self._pre[op])
        rounds.append(len(cut))

    monkeypatch.setattr(LMCutHeuristic, "_update_exploration", checked)
    for task in random_tasks:
        heuristic = LMCutHeuristic(task)
        for state in state_space(task).parent:
            sources[:] = [*facts_of(state), len(task.facts)]
            heuristic(SearchNode(state))
    assert len(rounds) > 100
