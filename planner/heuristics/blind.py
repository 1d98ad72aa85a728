"""The blind heuristic: goal states cost nothing, any other state at least one operator."""

from __future__ import annotations

import math

from toolsmith.planner.node import SearchNode
from toolsmith.planner.task import Task


class BlindHeuristic:
    """0 in goal states, else the cheapest enabled operator's cost (admissible).

    With no enabled operator a non-goal state can never reach the goal, so it gets ``math.inf``.
    """

    def __init__(self, task: Task, disabled: frozenset[int] = frozenset()) -> None:
        """Find the cheapest operator of ``task`` that is not ``disabled``.

        Args:
            task: The grounded task.
            disabled: Indices of operators treated as absent.

        """
        self._task = task
        self._min_cost = min(
            (op.cost for index, op in enumerate(task.operators) if index not in disabled),
            default=math.inf,
        )

    def __call__(self, node: SearchNode) -> float:
        """Return 0 if ``node.state`` is a goal state, else the cheapest operator cost."""
        return 0.0 if self._task.is_goal(node.state) else self._min_cost
