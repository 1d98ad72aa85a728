"""Delete-relaxation heuristics h_max, h_add and h_FF on one shared exploration core.

The core is a generalized Dijkstra over facts: each operator keeps a counter of preconditions not
yet settled, and fires once the counter reaches zero. Because facts settle in nondecreasing
distance order, an operator's h_max cost is its cost plus the distance of the precondition that
settled last, and its h_add cost is its cost plus the running sum of its preconditions' distances.
Negative preconditions and negative goals are ignored, which keeps the relaxation admissible.
"""

from __future__ import annotations

import math
from collections.abc import Container
from heapq import heappop, heappush

from toolsmith.planner.node import SearchNode
from toolsmith.planner.task import Task, facts_of


class RelaxedExploration:
    """Delete-relaxed reachability over a task's facts, shared by the relaxation heuristics.

    Attributes:
        task: The task explored.
        goals: The positive goal facts, sorted.
        pre: Operator index -> its distinct preconditions (disabled operators included).
        add: Operator index -> its distinct add effects.
        cost: Operator index -> its cost.
        achievers: Fact -> the enabled operators that add it.

    """

    def __init__(self, task: Task, disabled: frozenset[int] = frozenset()) -> None:
        """Precompute the per-fact and per-operator lists the exploration walks.

        Args:
            task: The grounded task.
            disabled: Indices of operators treated as absent.

        """
        n_facts = len(task.facts)
        self.task = task
        self.goals: tuple[int, ...] = tuple(sorted(task.goals))
        self.pre: list[tuple[int, ...]] = [tuple(sorted(set(op.pre))) for op in task.operators]
        self.add: list[tuple[int, ...]] = [tuple(sorted(set(op.add))) for op in task.operators]
        self.cost: list[float] = [op.cost for op in task.operators]
        self.achievers: list[list[int]] = [[] for _ in range(n_facts)]
        self._num_pre = [len(pre) for pre in self.pre]
        self._precondition_of: list[list[int]] = [[] for _ in range(n_facts)]
        self._free_ops: list[int] = []
        self._is_goal = [False] * n_facts
        for goal in self.goals:
            self._is_goal[goal] = True
        for index in range(len(task.operators)):
            if index in disabled:
                continue
            for fact in self.pre[index]:
                self._precondition_of[fact].append(index)
            for fact in self.add[index]:
                self.achievers[fact].append(index)
            if not self.pre[index]:
                self._free_ops.append(index)

    def explore(self, state: int, additive: bool) -> tuple[list[float], list[int]]:
        """Run the relaxed Dijkstra from ``state`` until every goal fact has settled.

        Args:
            state: The state to explore from.
            additive: ``True`` for h_add costs (sum over preconditions), ``False`` for h_max.

        Returns:
            ``(distance, supporter)``: per fact its relaxed cost (``math.inf`` if unreached) and
            the operator that achieved it cheapest (-1 for facts true in ``state`` or unreached).
            Only goal facts and the facts their supporters depend on are guaranteed final.

        """
        distance = [math.inf] * len(self._is_goal)
        supporter = [-1] * len(self._is_goal)
        heap = self._seed(state, distance, supporter)
        unsat = self._num_pre.copy()
        acc = [0.0] * len(unsat)
        precondition_of, add, cost, is_goal = (
            self._precondition_of,
            self.add,
            self.cost,
            self._is_goal,
        )
        goals_left = len(self.goals)
        while heap and goals_left:
            dist, fact = heappop(heap)
            if dist > distance[fact]:
                continue  # stale entry: the fact settled earlier at a lower cost
            if is_goal[fact]:
                goals_left -= 1
            for op in precondition_of[fact]:
                acc[op] = acc[op] + dist if additive else dist
                unsat[op] -= 1
                if unsat[op] == 0:
                    value = acc[op] + cost[op]
                    for effect in add[op]:
                        if value < distance[effect]:
                            distance[effect] = value
                            supporter[effect] = op
                            heappush(heap, (value, effect))
        return distance, supporter

    def _seed(
        self, state: int, distance: list[float], supporter: list[int]
    ) -> list[tuple[float, int]]:
        """Set the state's facts to distance 0, fire the precondition-free operators.

        Returns:
            The initial heap of ``(distance, fact)`` entries.

        """
        # facts_of yields ascending indices, so this list is already a valid heap.
        heap = [(0.0, fact) for fact in facts_of(state)]
        for _, fact in heap:
            distance[fact] = 0.0
        for op in self._free_ops:
            value = self.cost[op]
            for effect in self.add[op]:
                if value < distance[effect]:
                    distance[effect] = value
                    supporter[effect] = op
                    heappush(heap, (value, effect))
        return heap

    def goal_cost(self, distance: list[float], additive: bool) -> float:
        """Combine the goal facts' distances: their sum (h_add) or maximum (h_max)."""
        if not self.goals:
            return 0.0
        values = [distance[goal] for goal in self.goals]
        return sum(values) if additive else max(values)

    def relaxed_plan(self, supporter: list[int]) -> frozenset[int]:
        """Extract the relaxed plan that the best supporters form for the goal facts.

        Args:
            supporter: The supporter list from :meth:`explore`, with every goal reached.

        Returns:
            The indices of the relaxed plan's operators.

        """
        plan: set[int] = set()
        seen = set(self.goals)
        stack = list(self.goals)
        while stack:
            op = supporter[stack.pop()]
            if op < 0 or op in plan:
                continue
            plan.add(op)
            for fact in self.pre[op]:
                if fact not in seen:
                    seen.add(fact)
                    stack.append(fact)
        return frozenset(plan)

    def goal_reachable(self, state: int, excluded: Container[int] = ()) -> bool:
        """Return whether every goal fact is relaxed-reachable from ``state``.

        Args:
            state: The state to start from.
            excluded: Operator indices to leave out, in addition to the disabled ones.

        """
        reached = [False] * len(self._is_goal)
        queue = list(facts_of(state))
        for fact in queue:
            reached[fact] = True
        goals_left = sum(1 for goal in self.goals if not reached[goal])
        unsat = self._num_pre.copy()
        ready = [op for op in self._free_ops if op not in excluded]
        index = 0
        while goals_left:
            for op in ready:
                for effect in self.add[op]:
                    if not reached[effect]:
                        reached[effect] = True
                        queue.append(effect)
                        goals_left -= self._is_goal[effect]
            if index == len(queue):
                break
            ready = []
            for op in self._precondition_of[queue[index]]:
                unsat[op] -= 1
                if unsat[op] == 0 and op not in excluded:
                    ready.append(op)
            index += 1
        return goals_left == 0


class HMaxHeuristic:
    """h_max: the costliest goal fact under the max-cost delete relaxation (admissible)."""

    def __init__(self, task: Task, disabled: frozenset[int] = frozenset()) -> None:
        """Build the exploration core for ``task`` without the ``disabled`` operators."""
        self._core = RelaxedExploration(task, disabled)

    def __call__(self, node: SearchNode) -> float:
        """Return h_max of ``node.state`` (``math.inf`` if a goal is relaxed-unreachable)."""
        distance, _ = self._core.explore(node.state, additive=False)
        return self._core.goal_cost(distance, additive=False)


class HAddHeuristic:
    """h_add: the sum of the goal facts' additive relaxed costs (not admissible)."""

    def __init__(self, task: Task, disabled: frozenset[int] = frozenset()) -> None:
        """Build the exploration core for ``task`` without the ``disabled`` operators."""
        self._core = RelaxedExploration(task, disabled)

    def __call__(self, node: SearchNode) -> float:
        """Return h_add of ``node.state`` (``math.inf`` if a goal is relaxed-unreachable)."""
        distance, _ = self._core.explore(node.state, additive=True)
        return self._core.goal_cost(distance, additive=True)


class FFHeuristic:
    """h_FF: the cost of a relaxed plan read off the h_add best supporters (not admissible)."""

    def __init__(self, task: Task, disabled: frozenset[int] = frozenset()) -> None:
        """Build the exploration core for ``task`` without the ``disabled`` operators."""
        self._core = RelaxedExploration(task, disabled)
        self._operators = task.operators
        self._cached_state: int | None = None
        self._cached_plan: frozenset[int] | None = None

    def __call__(self, node: SearchNode) -> float:
        """Return the relaxed plan's cost for ``node.state`` (``math.inf`` for a dead end)."""
        plan = self._plan_for(node.state)
        if plan is None:
            return math.inf
        cost = self._core.cost
        return float(sum(cost[op] for op in plan))

    def helpful_actions(self, state: int) -> frozenset[int]:
        """Return the relaxed plan's operators for ``state`` that are applicable in it.

        Args:
            state: The state; its relaxed plan is reused if it was the last one evaluated.

        Returns:
            Operator indices (empty for a dead end).

        """
        plan = self._plan_for(state)
        if plan is None:
            return frozenset()
        return frozenset(op for op in plan if self._operators[op].applicable(state))

    def _plan_for(self, state: int) -> frozenset[int] | None:
        """Return the relaxed plan for ``state`` (``None`` for a dead end), cached per state."""
        if state != self._cached_state:
            distance, supporter = self._core.explore(state, additive=True)
            reachable = all(distance[goal] < math.inf for goal in self._core.goals)
            self._cached_plan = self._core.relaxed_plan(supporter) if reachable else None
            self._cached_state = state
        return self._cached_plan
