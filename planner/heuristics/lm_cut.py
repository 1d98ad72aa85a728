"""LM-cut (Helmert and Domshlak 2009): a sum of disjunctive action landmarks' costs.

Each round computes h_max under the remaining operator costs together with a precondition choice
function (pcf: one precondition of maximal h_max per operator). The justification graph has an
edge from an operator's chosen precondition to each of its add effects. The goal zone is every
fact that reaches the artificial goal fact over zero-cost edges; the cut is the set of operators
whose chosen precondition is reachable from the state without entering the goal zone and that
add a goal-zone fact. Every plan uses one of them, so the cut's cheapest cost is added to the
estimate and subtracted from every cut operator, until the goal's h_max is zero.

Two artificial facts keep the graph uniform: ``start`` is true in every state and is the only
precondition of operators that have none, and ``goal`` is added by a zero-cost operator whose
preconditions are the goal facts. Between rounds h_max is updated incrementally: costs only go
down, so only facts downstream of the cut can improve.
"""

from __future__ import annotations

import math
from heapq import heapify, heappop, heappush

from toolsmith.planner.node import SearchNode
from toolsmith.planner.task import Task, facts_of


class Justification:
    """The h_max values and precondition choice function of one LM-cut evaluation.

    Attributes:
        h: Fact -> its h_max under the remaining costs (``math.inf`` if unreachable).
        pcf: Operator -> its chosen precondition (-1 while unreachable).
        pcf_cost: Operator -> the h_max of its chosen precondition.
        by_pcf: Fact -> the operators that chose it, the justification graph's out-edges.

    """

    __slots__ = ("by_pcf", "h", "pcf", "pcf_cost")

    def __init__(self, n_facts: int, n_operators: int) -> None:
        self.h = [math.inf] * n_facts
        self.pcf = [-1] * n_operators
        self.pcf_cost = [math.inf] * n_operators
        self.by_pcf: list[list[int]] = [[] for _ in range(n_facts)]


class LMCutHeuristic:
    """The LM-cut heuristic (admissible, dominates h_max)."""

    def __init__(self, task: Task, disabled: frozenset[int] = frozenset()) -> None:
        """Build the relaxed operators, with the artificial start and goal facts.

        Args:
            task: The grounded task.
            disabled: Indices of operators treated as absent.

        """
        n_facts = len(task.facts)
        self._start = n_facts
        self._goal = n_facts + 1
        self._has_goals = bool(task.goals)
        self._pre: list[tuple[int, ...]] = []
        self._add: list[tuple[int, ...]] = []
        self._base_cost: list[float] = []
        for index, op in enumerate(task.operators):
            # An operator without add effects never helps in the relaxation.
            if index not in disabled and op.add:
                self._add_operator(op.pre, op.add, op.cost)
        self._add_operator(tuple(task.goals), (self._goal,), 0.0)
        self._num_pre = [len(pre) for pre in self._pre]
        self._precondition_of: list[list[int]] = [[] for _ in range(n_facts + 2)]
        self._achievers: list[list[int]] = [[] for _ in range(n_facts + 2)]
        for index, (pre, add) in enumerate(zip(self._pre, self._add, strict=True)):
            for fact in pre:
                self._precondition_of[fact].append(index)
            for fact in add:
                self._achievers[fact].append(index)

    def _add_operator(self, pre: tuple[int, ...], add: tuple[int, ...], cost: float) -> None:
        """Append one relaxed operator; an empty precondition becomes the start fact."""
        self._pre.append(tuple(sorted(set(pre))) or (self._start,))
        self._add.append(tuple(sorted(set(add))))
        self._base_cost.append(cost)

    def __call__(self, node: SearchNode) -> float:
        """Return the LM-cut value of ``node.state`` (``math.inf`` for a relaxed dead end)."""
        if not self._has_goals:
            return 0.0
        sources = [*facts_of(node.state), self._start]
        cost = self._base_cost.copy()
        graph = self._first_exploration(sources, cost)
        if graph.h[self._goal] == math.inf:
            return math.inf
        total = 0.0
        # Each round zeroes at least one cost in the cut, and a zero-cost operator is never cut
        # again, so this ends after at most one round per operator.
        while graph.h[self._goal] > 0.0:
            cut = self._find_cut(sources, graph, cost)
            least = min(cost[op] for op in cut)
            total += least
            for op in cut:
                cost[op] -= least
            self._update_exploration(cut, cost, graph)
        return total

    def _first_exploration(self, sources: list[int], cost: list[float]) -> Justification:
        """Compute h_max from the source facts, choosing each operator's costliest precondition.

        Args:
            sources: The facts true in the state, plus the start fact (ascending).
            cost: The remaining operator costs.

        Returns:
            The h_max values and the justification graph.

        """
        graph = Justification(len(self._precondition_of), len(self._pre))
        h, pcf, pcf_cost, by_pcf = graph.h, graph.pcf, graph.pcf_cost, graph.by_pcf
        unsat = self._num_pre.copy()
        heap = [(0.0, fact) for fact in sources]  # ascending facts: already a valid heap
        for fact in sources:
            h[fact] = 0.0
        precondition_of, add = self._precondition_of, self._add
        while heap:
            dist, fact = heappop(heap)
            if dist > h[fact]:
                continue
            for op in precondition_of[fact]:
                unsat[op] -= 1
                if unsat[op] == 0:
                    # Facts settle in nondecreasing h_max, so the last one is a costliest.
                    pcf[op] = fact
                    pcf_cost[op] = dist
                    by_pcf[fact].append(op)
                    value = dist + cost[op]
                    for effect in add[op]:
                        if value < h[effect]:
                            h[effect] = value
                            heappush(heap, (value, effect))
        return graph

    def _goal_zone(self, pcf: list[int], cost: list[float]) -> list[bool]:
        """Mark the facts from which the goal fact is reached over zero-cost justification edges."""
        zone = [False] * len(self._precondition_of)
        zone[self._goal] = True
        stack = [self._goal]
        while stack:
            for op in self._achievers[stack.pop()]:
                chosen = pcf[op]
                if chosen >= 0 and cost[op] == 0.0 and not zone[chosen]:
                    zone[chosen] = True
                    stack.append(chosen)
        return zone

    def _find_cut(self, sources: list[int], graph: Justification, cost: list[float]) -> list[int]:
        """Return the operators leading from the source side of the graph into the goal zone."""
        zone = self._goal_zone(graph.pcf, cost)
        seen = [False] * len(zone)
        for fact in sources:
            seen[fact] = True
        stack = list(sources)
        cut: list[int] = []
        add, by_pcf = self._add, graph.by_pcf
        while stack:
            for op in by_pcf[stack.pop()]:
                crosses = False
                for effect in add[op]:
                    if zone[effect]:
                        crosses = True
                    elif not seen[effect]:
                        seen[effect] = True
                        stack.append(effect)
                if crosses:
                    cut.append(op)
        return cut

    def _update_exploration(self, cut: list[int], cost: list[float], graph: Justification) -> None:
        """Bring ``graph`` up to date after the costs of the ``cut`` operators went down.

        Values only decrease, so improvements propagate from the cut's effects. When a chosen
        precondition improves, the operator picks its costliest precondition again; if that is
        still to improve, its own improvement reaches the operator later.
        """
        h, pcf, pcf_cost, by_pcf = graph.h, graph.pcf, graph.pcf_cost, graph.by_pcf
        heap: list[tuple[float, int]] = []
        for op in cut:
            value = pcf_cost[op] + cost[op]
            for effect in self._add[op]:
                if value < h[effect]:
                    h[effect] = value
                    heap.append((value, effect))
        heapify(heap)
        pre, add = self._pre, self._add
        while heap:
            dist, fact = heappop(heap)
            if dist > h[fact]:
                continue
            for op in [op for op in by_pcf[fact] if pcf_cost[op] > dist]:
                chosen = max(pre[op], key=h.__getitem__)
                if chosen != fact:
                    by_pcf[fact].remove(op)
                    by_pcf[chosen].append(op)
                    pcf[op] = chosen
                if h[chosen] < pcf_cost[op]:
                    pcf_cost[op] = h[chosen]
                    value = h[chosen] + cost[op]
                    for effect in add[op]:
                        if value < h[effect]:
                            h[effect] = value
                            heappush(heap, (value, effect))
