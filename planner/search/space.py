"""The search space over a grounded task: successor generation with merged equivalent operators.

Operators with the same preconditions and effects reach the same successor from any state; the
90 groundings of ``join-flip(?x ?y)`` are the typical case once the static ``isDiff`` facts are
eliminated. They are merged into one group whose representative is the allowed member with the
highest feature score phi (ties: the first grounding), so the feature score orders constructions
without multiplying states. Successor generation is indexed by one precondition fact per group.
"""

from __future__ import annotations

from collections.abc import Mapping

from planner.task import Task

Successor = tuple[int, int, float, float]
"""One successor: (operator index of the group's chosen member, state, cost, phi contributed)."""


class SearchSpace:
    """Successor generation for one search call.

    Args:
        task: The grounded task.
        phi: Feature score per operator index for the construction operators that are allowed;
            ``None`` means no feature guidance (every construction allowed, phi = 0).
        construction_ops: Indices of the operators that build a tool (``join-*``); those not in
            ``phi`` are disallowed when ``phi`` is given.
        excluded: Operator indices never to use (failed constructions).
        single_construction: Allow at most one construction per plan: a construction operator
            applies only while no tool fact (a fact some construction adds that is false
            initially) holds. One attempt builds one tool; without this rule a plan could
            collect phi by building tools it does not use.

    """

    def __init__(
        self,
        task: Task,
        phi: Mapping[int, float] | None = None,
        construction_ops: frozenset[int] = frozenset(),
        excluded: frozenset[int] = frozenset(),
        single_construction: bool = True,
    ) -> None:
        self.task = task
        tool_mask = 0
        if single_construction:
            for i in construction_ops:
                tool_mask |= task.operators[i].add_mask
            tool_mask &= ~task.initial_state
        self._tool_mask = tool_mask
        self.use_phi = phi is not None
        groups: dict[tuple[int, int, int, int, float], list[int]] = {}
        for i, op in enumerate(task.operators):
            key = (op.pre_mask, op.neg_mask, op.add_mask, op.keep_mask, op.cost)
            groups.setdefault(key, []).append(i)
        self.canonical: dict[int, int] = {}
        self.disabled: set[int] = set()
        self._always: list[tuple[int, int, int, int, int, float, float]] = []
        self._by_fact: dict[int, list[tuple[int, int, int, int, int, float, float]]] = {}
        for members in groups.values():
            self._add_group(members, phi, construction_ops, excluded)
        self._watched = sorted(self._by_fact)

    def _add_group(
        self,
        members: list[int],
        phi: Mapping[int, float] | None,
        construction_ops: frozenset[int],
        excluded: frozenset[int],
    ) -> None:
        """Pick the group's representative and index it under one of its preconditions."""
        best: tuple[float, int] | None = None
        for i in members:
            if i in excluded:
                continue
            if i in construction_ops and phi is not None and i not in phi:
                continue
            score = phi.get(i, 0.0) if phi is not None else 0.0
            if best is None or score > best[0]:
                best = (score, i)
        if best is None:
            self.disabled.update(members)
            return
        score, rep = best
        for i in members:
            self.canonical[i] = rep
        op = self.task.operators[rep]
        neg = op.neg_mask | (self._tool_mask if rep in construction_ops else 0)
        entry = (rep, op.pre_mask, neg, op.keep_mask, op.add_mask, op.cost, score)
        if not op.pre:
            self._always.append(entry)
        else:
            # Watch the precondition fact that is false initially if there is one: it is the
            # more selective key, since most states still resemble the initial one.
            init = self.task.initial_state
            key = next((f for f in reversed(op.pre) if not init >> f & 1), op.pre[-1])
            self._by_fact.setdefault(key, []).append(entry)

    @property
    def initial_state(self) -> int:
        """The task's initial state."""
        return self.task.initial_state

    def is_goal(self, state: int) -> bool:
        """Return whether ``state`` satisfies the goal."""
        return self.task.is_goal(state)

    def successors(self, state: int) -> list[Successor]:
        """Return the successors of ``state`` through every applicable operator group.

        Operators that lead back to ``state`` itself are skipped.
        """
        result: list[Successor] = []
        candidates = [self._always]
        candidates.extend(self._by_fact[f] for f in self._watched if state >> f & 1)
        for bucket in candidates:
            for rep, pre, neg, keep, add, cost, score in bucket:
                if state & pre == pre and not state & neg:
                    succ = (state & keep) | add
                    if succ != state:
                        result.append((rep, succ, cost, score))
        return result
