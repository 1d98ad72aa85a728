"""Execution monitoring: does the world report the facts an action was expected to achieve?

After each action, the executive forms the state the world reports: the believed state with
every fact the world can observe set from the world (:class:`WorldFacts`), then asks the
action's :class:`ExpectedFactsMonitor` whether to replan (after predicators'
``ExpectedAtomsMonitor``: ``step(state) -> bool``, True when an expected fact is missing).

Observable facts:

- what a construction adds (``(has-spatula)``, ``(attached x y)``): true when the hand holds a
  tool whose handle and action part are that construction's, joined and not come apart;
- what a tool-use action adds or deletes (``(flipped egg)``, ``(proud nail1 wood-block)``): from
  the check of the action's prop (:data:`manipulation.skills.TASK_PROPS`), which reads the
  physics state.

Every other fact keeps its believed value: the world has no sensor for it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from toolsmith.planner.task import Operator, Task, facts_of

HeldPair = Callable[[], tuple[str, str] | None]
"""Returns the (action part, handle) the hand holds joined and intact, or None."""

PropCheck = Callable[[str], bool | None]
"""Returns whether the prop of a tool-use action passes its check (None: no such prop)."""


@dataclass(frozen=True)
class ExpectedFactsMonitor:
    """Flags a replan when the state misses what an operator should have achieved.

    Attributes:
        task: The grounded task (for fact names).
        expected: Facts that must hold after the action (its add effects).
        absent: Facts that must not hold after it (its delete effects it does not re-add).
    """

    task: Task
    expected: frozenset[int]
    absent: frozenset[int]

    @classmethod
    def for_operator(cls, task: Task, op: Operator) -> ExpectedFactsMonitor:
        """Return the monitor of ``op``'s effects."""
        return cls(task, frozenset(op.add), frozenset(op.delete) - frozenset(op.add))

    def step(self, state: int) -> bool:
        """Return True when ``state`` misses an expected fact or holds an absent one."""
        return bool(self.mismatches(state))

    def mismatches(self, state: int) -> list[str]:
        """Return the facts that disagree, as ``(fact)`` or ``not (fact)``, in index order."""
        missing = [self.task.facts[f] for f in sorted(self.expected) if not state >> f & 1]
        extra = [f"not {self.task.facts[f]}" for f in sorted(self.absent) if state >> f & 1]
        return missing + extra


class WorldFacts:
    """Reads the facts the world can observe and overwrites them in a believed state.

    Args:
        task: The grounded task.
        binding: Part symbol -> real object name.
        held_pair: What the hand holds (see :data:`HeldPair`).
        prop_check: The check of a tool-use action's prop (see :data:`PropCheck`).
        use_actions: The operator names that are tool-use actions with a prop in this world.
    """

    def __init__(
        self,
        task: Task,
        binding: Mapping[str, str],
        held_pair: HeldPair,
        prop_check: PropCheck,
        use_actions: frozenset[str],
    ) -> None:
        self.task = task
        self._held_pair = held_pair
        self._prop_check = prop_check
        self._built: dict[int, set[tuple[str, str]]] = {}
        # Fact -> the tool-use actions that add it (True) or delete it (False). A fact two
        # actions add (an adaptability task's goal) holds when either's prop check passes.
        self._used: dict[int, set[tuple[str, bool]]] = {}
        for op in task.operators:
            if op.construction_tool is not None:
                pair = (binding.get(op.args[0], op.args[0]), binding.get(op.args[1], op.args[1]))
                for f in op.add:
                    self._built.setdefault(f, set()).add(pair)
            elif op.name in use_actions:
                for f in op.add:
                    self._used.setdefault(f, set()).add((op.name, True))
                for f in set(op.delete) - set(op.add):
                    self._used.setdefault(f, set()).add((op.name, False))

    @property
    def observable(self) -> frozenset[int]:
        """The facts the world reports."""
        return frozenset(self._built) | frozenset(self._used)

    def observe(self) -> dict[int, bool]:
        """Return every observable fact's value in the world now."""
        held = self._held_pair()
        values = {f: held is not None and held in pairs for f, pairs in self._built.items()}
        checks: dict[str, bool | None] = {}
        for f, effects in self._used.items():
            for action, _ in effects:
                if action not in checks:
                    checks[action] = self._prop_check(action)
            adds = [checks[a] for a, added in effects if added and checks[a] is not None]
            deletes = [checks[a] for a, added in effects if not added and checks[a] is not None]
            if any(adds):
                values[f] = True
            elif deletes:
                values[f] = not any(deletes)
            elif adds:
                values[f] = False
        return values

    def reported(self, believed: int) -> int:
        """Return ``believed`` with every observable fact set as the world reports it."""
        state = believed
        for f, value in self.observe().items():
            state = state | (1 << f) if value else state & ~(1 << f)
        return state


def describe(task: Task, state: int) -> list[str]:
    """Return the facts true in ``state``, for reports."""
    return [task.facts[f] for f in facts_of(state)]
