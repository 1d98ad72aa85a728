"""Plan operators -> what the robot does: a physical skill or a symbolic action.

A plan from the FGS planner is a sequence of grounded operators. Two kinds run physically:

- ``join-<tool> ?x ?y`` -> :class:`manipulation.skills.JoinSkill` (action part ``x``, handle
  ``y``, real names through the scenario's binding);
- the scenario's tool-use action (``flip``, ``hit``, ...; either of two for an adaptability task)
  -> :class:`manipulation.skills.UseSkill`, judged by the task prop's physical check.

Every other operator (grab, pour, fry, ... in richer domains) is symbolic: the executive checks
its preconditions against the believed state and applies its effects. :data:`STEP_KINDS` is the
registry of the kinds.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import dataclass

from toolsmith.planner.planning import Plan
from toolsmith.planner.task import Operator, Task

JOIN = "join"
USE = "use"
SYMBOLIC = "symbolic"
STEP_KINDS: Mapping[str, str] = {
    JOIN: "build the tool with the join skill",
    USE: "use the tool on the task's prop with the use skill",
    SYMBOLIC: "apply the effects to the believed state after checking the preconditions",
}
"""Step kind -> what running a step of that kind does."""


@dataclass(frozen=True)
class PlanStep:
    """One plan operator, mapped to what runs it.

    Attributes:
        index: The operator's index into ``Task.operators``.
        kind: One of :data:`STEP_KINDS`.
        label: The PDDL step with real object names, e.g. ``(join-flip metal_square tongs)``.
        tool: The tool-use action a ``join`` builds or a ``use`` runs, else ``""``.
        action_part: The real action part of a ``join``, else ``""``.
        handle: The real handle of a ``join``, else ``""``.
    """

    index: int
    kind: str
    label: str
    tool: str = ""
    action_part: str = ""
    handle: str = ""

    def __post_init__(self) -> None:
        """Check the kind and that a join names both parts."""
        if self.kind not in STEP_KINDS:
            raise ValueError(f"step kind {self.kind!r} (known: {', '.join(STEP_KINDS)})")
        if self.kind == JOIN and not (self.action_part and self.handle and self.tool):
            raise ValueError(f"{self.label}: a join step needs a tool, an action part and a handle")


UseActions = str | Collection[str]
"""The scenario's tool-use action, or the actions of an adaptability task."""


def step_kind(op: Operator, use_actions: UseActions) -> str:
    """Return how ``op`` runs when the scenario's tool-use actions are ``use_actions``."""
    if op.construction_tool is not None:
        return JOIN
    uses = (use_actions,) if isinstance(use_actions, str) else use_actions
    if op.name in uses:
        return USE
    return SYMBOLIC


def map_step(
    task: Task, index: int, binding: Mapping[str, str], use_actions: UseActions
) -> PlanStep:
    """Return the step that runs operator ``index`` of ``task``."""
    op = task.operators[index]
    names = [binding.get(a, a) for a in op.args]
    label = "(" + " ".join((op.name, *names)) + ")"
    kind = step_kind(op, use_actions)
    if kind == JOIN:
        return PlanStep(index, kind, label, op.construction_tool or "", names[0], names[1])
    if kind == USE:
        return PlanStep(index, kind, label, op.name)
    return PlanStep(index, kind, label)


def map_plan(
    plan: Plan, task: Task, binding: Mapping[str, str], use_actions: UseActions
) -> tuple[PlanStep, ...]:
    """Return the steps of ``plan`` in order.

    Args:
        plan: A plan for ``task``.
        task: The grounded task.
        binding: Part symbol -> real object name.
        use_actions: The scenario's tool-use action (the one its prop checks), or the actions
            of an adaptability task.
    """
    return tuple(map_step(task, i, binding, use_actions) for i in plan.indices)


def construction_index(task: Task, tool: str, part_symbol: str, handle_symbol: str) -> int | None:
    """Return the operator ``join-<tool> part handle`` of ``task``, or None when it has none.

    Grounding prunes constructions that cannot help reach the goal, so a pair the domain does
    not allow for this task has no operator.
    """
    for i, op in enumerate(task.operators):
        if op.construction_tool == tool and op.args[:2] == (part_symbol, handle_symbol):
            return i
    return None


def replace_construction(task: Task, indices: tuple[int, ...], new_op: int) -> tuple[int, ...]:
    """Return ``indices`` with its construction operator replaced by ``new_op``.

    Raises:
        ValueError: The plan has no construction.
    """
    joins = [k for k, i in enumerate(indices) if task.operators[i].construction_tool is not None]
    if not joins:
        raise ValueError("the plan builds no tool")
    k = joins[-1]
    return (*indices[:k], new_op, *indices[k + 1 :])


def replays(task: Task, start: int, indices: tuple[int, ...]) -> bool:
    """Return whether the operators apply one after the other from ``start`` and reach the goal."""
    state = start
    for i in indices:
        op = task.operators[i]
        if not op.applicable(state):
            return False
        state = op.apply(state)
    return task.is_goal(state)
