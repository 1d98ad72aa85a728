"""Properties on seeded random tasks, checked against a brute-force optimal-cost oracle."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import pytest

from toolsmith.planner.heuristics import HEURISTICS
from toolsmith.planner.heuristics.lm_cut import Justification, LMCutHeuristic
from toolsmith.planner.heuristics.relaxation import FFHeuristic, HAddHeuristic, HMaxHeuristic
from toolsmith.planner.node import SearchNode
from toolsmith.planner.task import Task, facts_of

EPS = 1e-9
ADMISSIBLE = ("blind", "hmax", "lmcount", "lmcut")


def evaluate_along_paths(
    task: Task, space: Any, name: str, disabled: frozenset[int]
) -> list[tuple[int, float]]:
    """Return (state, value) for every node of every root-to-state chain, evaluated in order."""
    values = []
    for state in space.parent:
        heuristic = HEURISTICS[name](task, disabled)
        values.extend((node.state, heuristic(node)) for node in space.chain(state))
    return values


def test_admissible_heuristics_never_exceed_the_optimal_cost(
    random_tasks: list[Task], state_space: Callable[[Task], Any]
) -> None:
    for task in random_tasks:
        space = state_space(task)
        for name in ADMISSIBLE:
            values = evaluate_along_paths(task, space, name, frozenset())
            for state, value in values:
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
        self: LMCutHeuristic, cut: list[int], cost: list[float], graph: Justification
    ) -> None:
        update(self, cut, cost, graph)
        fresh = self._first_exploration(sources, cost)
        assert fresh.h == graph.h
        for op, chosen in enumerate(graph.pcf):
            if chosen >= 0:
                assert op in graph.by_pcf[chosen]
                assert (
                    graph.h[chosen] == graph.pcf_cost[op] == max(graph.h[p] for p in self._pre[op])
                )
        assert sum(map(len, graph.by_pcf)) == sum(chosen >= 0 for chosen in graph.pcf)
        rounds.append(len(cut))

    monkeypatch.setattr(LMCutHeuristic, "_update_exploration", checked)
    for task in random_tasks:
        heuristic = LMCutHeuristic(task)
        for state in state_space(task).parent:
            sources[:] = [*facts_of(state), len(task.facts)]
            heuristic(SearchNode(state))
    assert len(rounds) > 100
