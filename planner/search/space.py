"""The search space over a grounded task: successor generation with merged equivalent operators.

Operators with the same preconditions and effects reach the same successor from any state; the
90 groundings of ``join-flip(?x ?y)`` are the typical case once the static ``isDiff`` facts are
eliminated. :class:`OperatorGroups` merges them once per task, indexes the groups by their
precondition facts in lookup tables, and caches which groups apply in each state, so later
searches on the same task (replanning after a failed construction) reuse that work.
:class:`SearchSpace` then picks, for one search call, each group's representative: the allowed
member with the highest feature score phi (ties: the first grounding). The feature score thus
orders constructions without multiplying states.
"""

from __future__ import annotations

from collections.abc import Mapping

from toolsmith.planner.task import Task, facts_of

Successor = tuple[int, int, float, float]
"""One successor: (operator index of the group's chosen member, state, cost, phi contributed)."""

_CACHE_LIMIT = 400_000
"""States whose applicable groups are remembered; the cache is cleared beyond this."""


def construction_operators(task: Task) -> frozenset[int]:
    """Return the indices of the operators that build a tool (named ``join-<tool>``)."""
    return frozenset(i for i, op in enumerate(task.operators) if op.construction_tool is not None)


_CHUNK_BITS = 8
"""Facts per lookup table of the successor generator (256 entries per table)."""


class OperatorGroups:
    """The task's operators merged by identical preconditions, effects and cost.

    Successor generation is table-driven: the facts are cut into chunks of eight, and for each
    chunk and each of its 256 possible values a precomputed bitset says which groups that
    value rules out (a precondition fact false, or a negative precondition fact true). A state
    is then one table lookup per chunk; the groups left are exactly the applicable ones.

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
            key = (op.pre_mask, op.neg_mask, op.add_mask, op.keep_mask, op.cost)
            keyed.setdefault(key, []).append(i)
        self.members: list[tuple[int, ...]] = [tuple(m) for m in keyed.values()]
        self.cost: list[float] = []
        self._effects: list[tuple[int, int]] = []
        needs_true = [0] * len(task.facts)
        needs_false = [0] * len(task.facts)
        for gid, members in enumerate(self.members):
            op = task.operators[members[0]]
            self.cost.append(op.cost)
            self._effects.append((op.keep_mask, op.add_mask))
            builds = any(i in self.construction_ops for i in members)
            for f in op.pre:
                needs_true[f] |= 1 << gid
            for f in facts_of(op.neg_mask | (tool_mask if builds else 0)):
                needs_false[f] |= 1 << gid
        self._all = (1 << len(self.members)) - 1
        self._tables = [
            self._chunk_table(needs_true[lo : lo + _CHUNK_BITS], needs_false[lo : lo + _CHUNK_BITS])
            for lo in range(0, len(task.facts), _CHUNK_BITS)
        ]
        self._cache: dict[int, list[tuple[int, int]]] = {}

    @staticmethod
    def _chunk_table(needs_true: list[int], needs_false: list[int]) -> list[int]:
        """Return, for each value of a chunk of facts, the groups that value rules out."""
        table = [0] * (1 << len(needs_true))
        for value in range(len(table)):
            blocked = 0
            for bit, (need, forbid) in enumerate(zip(needs_true, needs_false, strict=True)):
                blocked |= forbid if value >> bit & 1 else need
            table[value] = blocked
        return table

    def applicable(self, state: int) -> list[tuple[int, int]]:
        """Return ``(group, successor state)`` for every group applicable in ``state``.

        Groups leading back to ``state`` itself are left out. Results are cached per state.
        """
        cached = self._cache.get(state)
        if cached is not None:
            return cached
        blocked = 0
        rest = state
        for table in self._tables:
            blocked |= table[rest & 0xFF]
            rest >>= _CHUNK_BITS
        groups = self._all & ~blocked
        result: list[tuple[int, int]] = []
        effects = self._effects
        while groups:
            low = groups & -groups
            gid = low.bit_length() - 1
            groups ^= low
            keep, add = effects[gid]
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
