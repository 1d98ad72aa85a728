"""Enforced hill-climbing (Hoffmann & Nebel's FF) on ``h - phi``, with helpful actions."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable

from toolsmith.planner.heuristics.base import Heuristic
from toolsmith.planner.node import SearchNode
from toolsmith.planner.search.space import SearchSpace
from toolsmith.planner.search.statistics import Deadline, SearchStatistics

HelpfulActions = Callable[[int], frozenset[int]]
"""Maps a state to the operator indices worth trying first there (FF's helpful actions)."""


def _improve(
    space: SearchSpace,
    heuristic: Heuristic,
    start: SearchNode,
    bound: float,
    helpful: HelpfulActions | None,
    stats: SearchStatistics,
    deadline: Deadline | None,
) -> tuple[SearchNode, float] | None:
    """Breadth-first search from ``start`` for a node whose ``h - phi`` is below ``bound``."""
    queue: deque[SearchNode] = deque([start])
    seen = {start.state}
    while queue:
        if deadline is not None and deadline.passed():
            return None
        node = queue.popleft()
        stats.expanded += 1
        allowed = None
        if helpful is not None:
            allowed = {space.canonical.get(op, op) for op in helpful(node.state)}
        for op, succ, cost, phi in space.successors(node.state):
            if succ in seen or (allowed is not None and op not in allowed):
                continue
            seen.add(succ)
            stats.generated += 1
            child = SearchNode(succ, node.g + cost, node.phi + phi, node, op)
            value = heuristic(child) - child.phi
            stats.evaluated += 1
            if math.isinf(value):
                continue
            if value < bound or space.is_goal(succ):
                return child, value
            queue.append(child)
    return None


def enforced_hill_climbing(
    space: SearchSpace,
    heuristic: Heuristic,
    stats: SearchStatistics,
    helpful: HelpfulActions | None = None,
    deadline: Deadline | None = None,
) -> SearchNode | None:
    """Climb to a goal by breadth-first searches for strictly better ``h - phi``.

    Each improvement step first tries only helpful actions; if that finds nothing it retries
    with every applicable operator (as FF does). EHC is incomplete: it gives up when no better
    state is reachable from a plateau.

    Args:
        space: Successor generation for this call.
        heuristic: The estimate (h_FF in the paper's configuration).
        stats: Filled with the search effort.
        helpful: Helpful actions per state, or ``None`` to use every operator.
        deadline: Optional wall-clock limit.

    Returns:
        A goal node, or ``None`` when the climb is stuck or time ran out.

    """
    node = SearchNode(space.initial_state)
    value = heuristic(node)
    stats.evaluated += 1
    if math.isinf(value):
        return None
    while not space.is_goal(node.state):
        found = _improve(space, heuristic, node, value, helpful, stats, deadline)
        if found is None and helpful is not None:
            found = _improve(space, heuristic, node, value, None, stats, deadline)
        if found is None:
            return None
        node, value = found
    return node
