"""Best-first search with duplicate detection that keeps, per state, the best phi at equal g.

A*, weighted A*, greedy best-first and uniform-cost search are this search with different
priority functions. A node replaces the one stored for its state when it reaches the state more
cheaply, or equally cheaply with a higher feature score phi; a replaced state is reopened, so
phi propagates to every state after a construction and goal nodes are ordered by it.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable
from itertools import count

from toolsmith.planner.heuristics.base import Heuristic
from toolsmith.planner.node import SearchNode
from toolsmith.planner.search.space import SearchSpace
from toolsmith.planner.search.statistics import Deadline, SearchStatistics

Priority = Callable[[float, float, float], float]
"""Maps (g, h, phi) to the value a node is ordered by (lowest first)."""


def best_first_search(
    space: SearchSpace,
    heuristic: Heuristic,
    priority: Priority,
    stats: SearchStatistics,
    deadline: Deadline | None = None,
) -> SearchNode | None:
    """Search for a goal node in order of ``priority``; ties go to lower h, then FIFO.

    Args:
        space: Successor generation for this call.
        heuristic: Evaluated once per generated node that is kept.
        priority: The ordering function over (g, h, phi).
        stats: Filled with expansions, generations and evaluations.
        deadline: Optional wall-clock limit, polled every expansion.

    Returns:
        The goal node reached, or ``None`` when the space is exhausted or time ran out.

    """
    root = SearchNode(space.initial_state)
    h = heuristic(root)
    stats.evaluated += 1
    if math.isinf(h):
        return None
    best: dict[int, SearchNode] = {root.state: root}
    tie = count()
    frontier: list[tuple[float, float, int, SearchNode]] = [(priority(0.0, h, 0.0), h, 0, root)]
    # Hot loop: counters and functions are kept in locals.
    push, pop, lookup, inf = heapq.heappush, heapq.heappop, best.get, math.inf
    successors, is_goal = space.successors, space.is_goal
    expanded = generated = evaluated = 0
    goal = None
    while frontier:
        node = pop(frontier)[3]
        if lookup(node.state) is not node:
            continue
        if is_goal(node.state):
            goal = node
            break
        if deadline is not None and deadline.passed():
            break
        expanded += 1
        g0, phi0 = node.g, node.phi
        for op, succ, cost, phi in successors(node.state):
            generated += 1
            g = g0 + cost
            total_phi = phi0 + phi
            old = lookup(succ)
            if old is not None and (g > old.g or (g == old.g and total_phi <= old.phi)):
                continue
            child = SearchNode(succ, g, total_phi, node, op)
            h = heuristic(child)
            evaluated += 1
            best[succ] = child
            if h != inf:
                # Ties: lower h first, then the newest node (LIFO), which dives on plateaus.
                push(frontier, (priority(g, h, total_phi), h, -next(tie), child))
    stats.expanded += expanded
    stats.generated += generated
    stats.evaluated += evaluated
    return goal


def astar_priority(use_phi: bool = True) -> Priority:
    """Return A*'s ordering ``g + h - phi`` (``g + h`` without feature guidance)."""
    if use_phi:
        return lambda g, h, phi: g + h - phi
    return lambda g, h, phi: g + h


def weighted_astar_priority(weight: float, use_phi: bool = True) -> Priority:
    """Return weighted A*'s ordering ``g + w * (h - phi)``.

    Raises:
        ValueError: The weight is below 1.

    """
    if weight < 1:
        raise ValueError(f"weighted A* needs a weight >= 1, got {weight}")
    if use_phi:
        return lambda g, h, phi: g + weight * (h - phi)
    return lambda g, h, phi: g + weight * h


def greedy_priority(use_phi: bool = True) -> Priority:
    """Return greedy best-first search's ordering ``h - phi``."""
    if use_phi:
        return lambda g, h, phi: h - phi
    return lambda g, h, phi: h


PHI_OFFSET = 2.0
"""Feature-guided UCS orders by ``g + 2 - phi``: phi is at most 2 (shape + material), so the
value stays at least ``g``."""


def uniform_cost_priority(use_phi: bool = True) -> Priority:
    """Return uniform-cost search's ordering ``g`` (``g + 2 - phi`` with feature guidance)."""
    if use_phi:
        return lambda g, h, phi: g + PHI_OFFSET - phi
    return lambda g, h, phi: g
