"""Grounded STRIPS tasks: facts as bit positions, states as Python ints used as bitsets.

A state is an ``int`` whose bit ``i`` is set when fact ``i`` holds. Subset tests and successor
generation are then single integer operations, and states hash cheaply.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field

from toolsmith.planner.construction import JOIN_PREFIX
from toolsmith.planner.errors import GroundingError


def mask_of(facts: Iterable[int]) -> int:
    """Return the bitset with the given fact indices set.

    Args:
        facts: Fact indices (non-negative ints).

    Returns:
        An int whose bit ``i`` is set for every ``i`` in ``facts``.

    """
    mask = 0
    for fact in facts:
        mask |= 1 << fact
    return mask


def facts_of(mask: int) -> Iterator[int]:
    """Yield the fact indices set in a bitset, lowest first.

    Args:
        mask: A bitset state or fact mask.

    Yields:
        The index of every set bit.

    """
    while mask:
        low = mask & -mask
        yield low.bit_length() - 1
        mask ^= low


@dataclass(frozen=True, slots=True)
class Operator:
    """A grounded STRIPS action.

    Attributes:
        name: The action schema's name, e.g. ``join-flip``.
        args: The objects bound to the schema's parameters, in order.
        pre: Fact indices that must hold.
        neg: Fact indices that must not hold (negative preconditions).
        add: Fact indices made true.
        delete: Fact indices made false (an add wins over a delete of the same fact).
        cost: The action's cost (1 for the unit-cost domains toolsmith reads).

    """

    name: str
    args: tuple[str, ...]
    pre: tuple[int, ...]
    neg: tuple[int, ...]
    add: tuple[int, ...]
    delete: tuple[int, ...]
    cost: float = 1.0
    pre_mask: int = field(init=False, repr=False, compare=False)
    neg_mask: int = field(init=False, repr=False, compare=False)
    add_mask: int = field(init=False, repr=False, compare=False)
    keep_mask: int = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Check the fact lists and precompute the bit masks."""
        if self.cost < 0:
            raise GroundingError(f"operator {self.label}: negative cost {self.cost}")
        add_mask = mask_of(self.add)
        object.__setattr__(self, "pre_mask", mask_of(self.pre))
        object.__setattr__(self, "neg_mask", mask_of(self.neg))
        object.__setattr__(self, "add_mask", add_mask)
        # The complement of the delete list, minus the adds: add-after-delete semantics.
        object.__setattr__(self, "keep_mask", ~(mask_of(self.delete) & ~add_mask))

    @property
    def construction_tool(self) -> str | None:
        """The tool this operator builds (``flip`` for ``join-flip``), or None for any other."""
        if self.name.startswith(JOIN_PREFIX):
            return self.name[len(JOIN_PREFIX) :]
        return None

    @property
    def label(self) -> str:
        """The operator as PDDL writes a plan step, e.g. ``(join-flip obj5 obj7)``."""
        return "(" + " ".join((self.name, *self.args)) + ")"

    def applicable(self, state: int) -> bool:
        """Return whether the operator's preconditions hold in ``state``."""
        return state & self.pre_mask == self.pre_mask and not state & self.neg_mask

    def apply(self, state: int) -> int:
        """Return the successor of ``state`` (the caller checks applicability)."""
        return (state & self.keep_mask) | self.add_mask


@dataclass(frozen=True)
class Task:
    """A grounded planning task.

    Attributes:
        name: The problem's name.
        facts: Fact index -> its text, e.g. ``(in eggs pan)``.
        init: Fact indices true in the initial state.
        goals: Fact indices that must hold in a goal state.
        goals_false: Fact indices that must not hold in a goal state (negative goals).
        operators: The grounded operators, after reachability pruning.

    """

    name: str
    facts: tuple[str, ...]
    init: frozenset[int]
    goals: frozenset[int]
    operators: tuple[Operator, ...]
    goals_false: frozenset[int] = frozenset()
    initial_state: int = field(init=False, repr=False, compare=False)
    goal_mask: int = field(init=False, repr=False, compare=False)
    goal_false_mask: int = field(init=False, repr=False, compare=False)
    fact_index: Mapping[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Check that every fact index is in range and precompute masks."""
        n = len(self.facts)
        for where, group in (("init", self.init), ("goals", self.goals)):
            bad = [f for f in group if not 0 <= f < n]
            if bad:
                raise GroundingError(f"task {self.name}: {where} has unknown fact indices {bad}")
        for op in self.operators:
            used = (*op.pre, *op.neg, *op.add, *op.delete)
            if any(not 0 <= f < n for f in used):
                raise GroundingError(f"task {self.name}: operator {op.label} uses unknown facts")
        object.__setattr__(self, "initial_state", mask_of(self.init))
        object.__setattr__(self, "goal_mask", mask_of(self.goals))
        object.__setattr__(self, "goal_false_mask", mask_of(self.goals_false))
        object.__setattr__(self, "fact_index", {text: i for i, text in enumerate(self.facts)})

    def is_goal(self, state: int) -> bool:
        """Return whether ``state`` satisfies every goal."""
        return state & self.goal_mask == self.goal_mask and not state & self.goal_false_mask

    def describe(self, state: int) -> list[str]:
        """Return the texts of the facts true in ``state``, in index order."""
        return [self.facts[f] for f in facts_of(state)]
