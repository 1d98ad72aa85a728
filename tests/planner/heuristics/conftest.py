"""Shared fixtures for the heuristic tests: seeded random tasks and a brute-force oracle."""

from __future__ import annotations

import heapq
import math
import random
from collections.abc import Callable
from dataclasses import dataclass

import pytest

from toolsmith.planner.node import SearchNode
from toolsmith.planner.task import Operator, Task


@dataclass(frozen=True)
class StateSpace:
    """Every state reachable from the initial state, with its optimal goal distance.

    Attributes:
        parent: State -> (predecessor state, operator index) on a breadth-first tree (the
            initial state maps to ``(None, None)``).
        h_star: State -> the cost of an optimal plan from it (``math.inf`` if none).
    """

    parent: dict[int, tuple[int | None, int | None]]
    h_star: dict[int, float]

    def chain(self, state: int) -> list[SearchNode]:
        """Return the search nodes from the root to ``state`` along the tree, root first."""
        steps: list[tuple[int, int | None]] = []
        current: int | None = state
        while current is not None:
            before, op = self.parent[current]
            steps.append((current, op))
            current = before
        nodes: list[SearchNode] = []
        for node_state, op in reversed(steps):
            parent = nodes[-1] if nodes else None
            nodes.append(SearchNode(node_state, parent=parent, op=op))
        return nodes


def explore_space(task: Task) -> StateSpace:
    """Enumerate the reachable states of ``task`` and solve them all by backward Dijkstra."""
    parent: dict[int, tuple[int | None, int | None]] = {task.initial_state: (None, None)}
    incoming: dict[int, list[tuple[int, float]]] = {}
    frontier = [task.initial_state]
    while frontier:
        state = frontier.pop(0)
        for index, op in enumerate(task.operators):
            if not op.applicable(state):
                continue
            successor = op.apply(state)
            incoming.setdefault(successor, []).append((state, op.cost))
            if successor not in parent:
                parent[successor] = (state, index)
                frontier.append(successor)
    h_star = dict.fromkeys(parent, math.inf)
    heap = [(0.0, state) for state in parent if task.is_goal(state)]
    for _, state in heap:
        h_star[state] = 0.0
    heapq.heapify(heap)
    while heap:
        dist, state = heapq.heappop(heap)
        if dist > h_star[state]:
            continue
        for before, cost in incoming.get(state, ()):
            if dist + cost < h_star[before]:
                h_star[before] = dist + cost
                heapq.heappush(heap, (dist + cost, before))
    return StateSpace(parent, h_star)


def random_task(rng: random.Random, name: str) -> Task:
    """Return a small random STRIPS task, with costs 0-3, negative preconditions and goals."""
    n_facts = rng.randint(3, 6)
    facts = tuple(f"(p{i})" for i in range(n_facts))
    operators = []
    for index in range(rng.randint(2, 7)):
        pre = rng.sample(range(n_facts), rng.randint(0, 2))
        others = [f for f in range(n_facts) if f not in pre]
        neg = rng.sample(others, 1) if rng.random() < 0.2 else []
        add = rng.sample(range(n_facts), rng.randint(1, 2))
        delete = rng.sample(range(n_facts), rng.randint(0, 2))
        cost = rng.choice((0.0, 1.0, 1.0, 1.0, 2.0, 3.0))
        operators.append(
            Operator(f"op{index}", (), tuple(pre), tuple(neg), tuple(add), tuple(delete), cost)
        )
    init = frozenset(rng.sample(range(n_facts), rng.randint(0, 2)))
    goals = frozenset(rng.sample(range(n_facts), rng.randint(1, 3)))
    spare = [f for f in range(n_facts) if f not in goals]
    goals_false = frozenset(rng.sample(spare, 1)) if spare and rng.random() < 0.2 else frozenset()
    return Task(name, facts, init, goals, tuple(operators), goals_false)


@pytest.fixture(scope="session")
def random_tasks() -> list[Task]:
    """Two hundred seeded random tasks."""
    rng = random.Random(20240617)
    return [random_task(rng, f"random{i}") for i in range(200)]


@pytest.fixture(scope="session")
def state_space() -> Callable[[Task], StateSpace]:
    """The brute-force oracle :func:`explore_space`."""
    return explore_space
