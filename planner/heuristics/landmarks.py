"""Landmark count: fact landmarks from relaxed reachability, uniform cost partitioning.

A fact is a landmark when the goal becomes relaxed-unreachable from the initial state once every
operator adding it is removed; goal facts always are. This is the definition pyperplan 2.1 uses,
so facts true initially count as landmarks only when they pass that test, which matters because
they take a share of their achievers' costs. Each operator's cost is split equally among the
landmarks it adds and a landmark costs the least share any achiever gives it, so the sum over
any set of landmarks never exceeds the cost of achieving them (admissible).

The heuristic is path dependent: a landmark stays reached once it held on the path to a node.
The landmarks still to reach are kept as a fact bitset in ``SearchNode.h_data``.
"""

from __future__ import annotations

import math
from collections import Counter

from toolsmith.planner.heuristics.relaxation import RelaxedExploration
from toolsmith.planner.node import SearchNode
from toolsmith.planner.task import Task, facts_of, mask_of

# Distinct unreached sets seen in one search stay few; the cap only bounds memory on huge runs.
_MEMO_LIMIT = 1 << 16


def find_landmarks(core: RelaxedExploration, state: int) -> frozenset[int]:
    """Return the fact landmarks of reaching the goal from ``state``.

    Only facts added by one relaxed plan are tested: removing the achievers of any other fact
    leaves that plan intact, so such a fact cannot be a landmark.

    Args:
        core: The relaxed exploration of the task (without its disabled operators).
        state: The state the landmarks are for (the initial state); the goal must be
            relaxed-reachable from it.

    Returns:
        The landmark facts, goal facts included.

    """
    _, supporter = core.explore(state, additive=True)
    goals = frozenset(core.goals)
    candidates = {fact for op in core.relaxed_plan(supporter) for fact in core.add[op]} - goals
    found = {
        fact
        for fact in candidates
        if not core.goal_reachable(state, frozenset(core.achievers[fact]))
    }
    return goals | found


def landmark_costs(core: RelaxedExploration, landmarks: frozenset[int]) -> dict[int, float]:
    """Partition operator costs uniformly among the landmarks each operator adds.

    Args:
        core: The relaxed exploration of the task (its achiever lists skip disabled operators).
        landmarks: The landmark facts.

    Returns:
        Landmark -> the smallest share of any of its achievers (``math.inf`` if it has none).

    """
    added = Counter(op for landmark in landmarks for op in core.achievers[landmark])
    return {
        landmark: min(
            (core.cost[op] / added[op] for op in core.achievers[landmark]), default=math.inf
        )
        for landmark in landmarks
    }


class LandmarkCountHeuristic:
    """Path-dependent landmark count with uniform cost partitioning (admissible).

    Attributes:
        landmarks: The fact landmarks (empty when the task is relaxed-unsolvable).
        costs: Landmark -> its share of the operator costs.

    """

    def __init__(self, task: Task, disabled: frozenset[int] = frozenset()) -> None:
        """Find the landmarks and their costs for ``task`` without the ``disabled`` operators.

        Args:
            task: The grounded task.
            disabled: Indices of operators treated as absent.

        """
        core = RelaxedExploration(task, disabled)
        self._solvable = core.goal_reachable(task.initial_state)
        self.landmarks = find_landmarks(core, task.initial_state) if self._solvable else frozenset()
        self.costs = landmark_costs(core, self.landmarks)
        self._landmark_mask = mask_of(self.landmarks)
        self._goal_mask = task.goal_mask
        self._fact_cost = [0.0] * len(task.facts)
        for landmark, cost in self.costs.items():
            self._fact_cost[landmark] = cost
        self._memo: dict[int, float] = {}

    def __call__(self, node: SearchNode) -> float:
        """Return the cost of the landmarks not yet reached plus the goal facts now false.

        Sets ``node.h_data`` to the bitset of landmarks not reached on the path to ``node``.
        """
        if not self._solvable:
            return math.inf
        state = node.state
        parent = node.parent
        before = self._landmark_mask if parent is None else self._unreached_at(parent)
        unreached = before & ~state
        node.h_data = unreached
        # A goal fact reached earlier but false now must be achieved again.
        mask = unreached | (self._goal_mask & ~state)
        value = self._memo.get(mask)
        if value is None:
            if len(self._memo) >= _MEMO_LIMIT:
                self._memo.clear()
            value = self._memo[mask] = self._sum_costs(mask)
        return value

    def _unreached_at(self, node: SearchNode) -> int:
        """Return the unreached-landmark bitset of ``node``, deriving it if it was not evaluated."""
        if isinstance(node.h_data, int):
            return node.h_data
        chain: list[SearchNode] = []
        current: SearchNode | None = node
        unreached = self._landmark_mask
        while current is not None:
            if isinstance(current.h_data, int):
                unreached = current.h_data
                break
            chain.append(current)
            current = current.parent
        for ancestor in reversed(chain):
            unreached &= ~ancestor.state
            ancestor.h_data = unreached
        return unreached

    def _sum_costs(self, mask: int) -> float:
        """Return the summed cost of the landmark facts set in ``mask``."""
        fact_cost = self._fact_cost
        return float(sum(fact_cost[fact] for fact in facts_of(mask)))
