"""The heuristic plug point: a callable class built from a task, evaluated per node."""

from __future__ import annotations

from typing import Protocol

from toolsmith.planner.node import SearchNode
from toolsmith.planner.task import Task


class Heuristic(Protocol):
    """Estimates the cost from a node's state to a goal; ``math.inf`` marks a dead end."""

    def __call__(self, node: SearchNode) -> float:
        """Return the estimate for ``node`` (a path-dependent heuristic may set ``node.h_data``)."""
        ...


class HeuristicFactory(Protocol):
    """Builds a heuristic for a task, ignoring the operators in ``disabled``."""

    def __call__(self, task: Task, disabled: frozenset[int] = frozenset()) -> Heuristic:
        """Return a heuristic for ``task`` that treats ``disabled`` operators as absent."""
        ...
