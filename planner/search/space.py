"""The search space over a grounded task: successor generation with merged equivalent operators.

Operators with the same preconditions and effects reach the same successor from any state; the
90 groundings of ``join-flip(?x ?y)`` are the typical case once the static ``isDiff`` facts are
eliminated. :class:`OperatorGroups` merges them once per task, indexes each group under one of
its precondition facts, and caches which groups apply in each state it has seen, so later
searches on the same task (replanning after a failed construction) reuse that work.
:class:`SearchSpace` then picks, for one search call, each group's representative: the allowed
member with the highest feature score phi (ties: the first grounding). The feature score thus
orders constructions without multiplying states.
"""

from __future__ import annotations

from collections.abc import Mapping

from planner.task import Task

Successor = tuple[int, int, float, float]
"""One successor: (operator index of the group's chosen member, state, cost, phi contributed)."""

JOIN_PREFIX = "join-"

_CACHE_LIMIT = 400_000
"""States whose applicable groups are remembered; the cache is cleared beyond this."""


def construction_operators(task: Task) -> frozenset[int]:
    """Return the indices of the operators that build a tool (named ``join-<tool>``)."""
    return frozenset(i for i, op in enumerate(task.operators) if op.name.startswith(JOIN_PREFIX))


class OperatorGroups:
    """The task's operators merged by identical preconditions, effects and cost.

    Args:
        task: The grounded task.
        single_construction: Allow at most one construction per plan: a construction group
            applies only while no tool fact (a fact some construction adds that is false
            initially) holds. One attempt builds one tool; without this rule a plan could
            collect phi by building tools it does not use.
    """

    def __init__(self, task: Task, single_construction: bool = True) -> None:
        self.task = task
        self.construction_ops = construction_operators(task)
        tool_mask = 0
        if single_construction:
            for i in self.construction_ops:
                tool_mask |= task.operators[i].add_mask
            tool_mask &= ~task.initial_state
        keyed: dict[tuple[int, int, int, int, float], list[int]] = {}
        for i, op in enumerate(task.operators):
            keyed.setdefault(
                (op.pre_mask, op.neg_mask, op.add_mask, op.keep_mask, op.cost), []
            ).append(i)
        self.members: list[tuple[int, ...]] = [tuple(m) for m in keyed.values()]
        self.cost: list[float] = []
        self._always: list[tuple[int, int, int, int, int]] = []
        self._by_fact: dict[int, list[tuple[int, int, int, int, int]]] = {}
        for gid, members in enumerate(self.members):
            op = task.operators[members[0]]
            self.cost.append(op.cost)
            builds = any(i in self.construction_ops for i in members)
            entry = (
                gid,
                op.pre_mask,
                op.neg_mask | (tool_mask if builds else 0),
                op.keep_mask,
                op.add_mask,
            )
            if not op.pre:
                self._always.append(entry)
            else:
                # Watch a precondition that is false initially if there is one: most states
                # still resemble the initial one, so it is the more selective key.
                init = task.initial_state
                key = next((f for f in reversed(op.pre) if not init >> f & 1), op.pre[-1])
                self._by_fact.setdefault(key, []).append(entry)
        self._watched = sorted(self._by_fact)
        self._cache: dict[int, list[tuple[int, int]]] = {}

    def applicable(self, state: int) -> list[tuple[int, int]]:
        """Return ``(group, successor state)`` for every group applicable in ``state``.

        Groups leading back to ``state`` itself are left out. Results are cached per state.
        """
        cached = self._cache.get(state)
        if cached is not None:
            return cached
        result: list[tuple[int, int]] = []
        buckets = [self._always]
        buckets.extend(self._by_fact[f] for f in self._watched if state >> f & 1)
        for bucket in buckets:
            for gid, pre, neg, keep, add in bucket:
                if state & pre == pre and not state & neg:
                    succ = (state & keep) | add
                    if succ != state:
                        result.append((gid, succ))
        if len(self._cache) >= _CACHE_LIMIT:
            self._cache.clear()
        self._cache[state] = result
        return result


class SearchSpace:
    """Successor generation for one search call.

    Args:
        task: The grounded task.
        phi: Feature score per operator index for the construction operators that are allowed;
            ``None`` means no feature guidance (every construction allowed, phi = 0).
        excluded: Operator indices never to use (failed constructions).
        groups: The task's operator groups, shared between calls; built here when absent.
    """

    def __init__(
        self,
        task: Task,
        phi: Mapping[int, float] | None = None,
        excluded: frozenset[int] = frozenset(),
        groups: OperatorGroups | None = None,
    ) -> None:
        self.task = task
        self.groups = groups if groups is not None else OperatorGroups(task)
        if self.groups.task is not task:
            raise ValueError("the operator groups belong to another task")
        self.use_phi = phi is not None
        self.canonical: dict[int, int] = {}
        self.disabled: set[int] = set()
        self._rep: list[int] = []
        self._phi: list[float] = []
        construction = self.groups.construction_ops
        for members in self.groups.members:
            best: tuple[float, int] | None = None
            for i in members:
                if i in excluded or (phi is not None and i in construction and i not in phi):
                    continue
                score = phi.get(i, 0.0) if phi is not None else 0.0
                if best is None or score > best[0]:
                    best = (score, i)
            if best is None:
                self.disabled.update(members)
                self._rep.append(-1)
                self._phi.append(0.0)
                continue
            self._rep.append(best[1])
            self._phi.append(best[0])
            for i in members:
                self.canonical[i] = best[1]

    @property
    def initial_state(self) -> int:
        """The task's initial state."""
        return self.task.initial_state

    def is_goal(self, state: int) -> bool:
        """Return whether ``state`` satisfies the goal."""
        return self.task.is_goal(state)

    def successors(self, state: int) -> list[Successor]:
        """Return the successors of ``state`` through every enabled operator group."""
        rep, phi, cost = self._rep, self._phi, self.groups.cost
        return [
            (rep[gid], succ, cost[gid], phi[gid])
            for gid, succ in self.groups.applicable(state)
            if rep[gid] >= 0
        ]
