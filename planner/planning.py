"""One search call: configuration, plans, results, and plan validation by replay."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from toolsmith.planner.errors import PlannerError
from toolsmith.planner.heuristics.base import Heuristic
from toolsmith.planner.node import SearchNode
from toolsmith.planner.search.best_first import (
    Priority,
    astar_priority,
    best_first_search,
    greedy_priority,
    uniform_cost_priority,
    weighted_astar_priority,
)
from toolsmith.planner.search.hill_climbing import enforced_hill_climbing
from toolsmith.planner.search.space import SearchSpace
from toolsmith.planner.search.statistics import Deadline, SearchStatistics
from toolsmith.planner.task import Operator, Task

SEARCHES = ("astar", "wastar", "gbfs", "ehc", "ucs")
"""The search algorithms, by the name the CLI takes."""


@dataclass(frozen=True)
class SearchConfig:
    """How to search.

    Attributes:
        search: One of :data:`SEARCHES`.
        heuristic: A name in :data:`planner.heuristics.HEURISTICS` (ignored by ``ucs``).
        weight: Weighted A*'s weight w.
        use_phi: Order constructions by the feature score (FGS); ``False`` is the plain planner.
        time_limit_s: Wall-clock limit per search call, or ``None``.

    """

    search: str = "astar"
    heuristic: str = "lmcount"
    weight: float = 5.0
    use_phi: bool = True
    time_limit_s: float | None = None

    def __post_init__(self) -> None:
        """Check the names and the weight."""
        from toolsmith.planner.heuristics import HEURISTICS

        if self.search not in SEARCHES:
            raise PlannerError(f"unknown search {self.search!r} (known: {', '.join(SEARCHES)})")
        if self.heuristic not in HEURISTICS:
            known = ", ".join(HEURISTICS)
            raise PlannerError(f"unknown heuristic {self.heuristic!r} (known: {known})")
        if not self.weight >= 1:
            raise PlannerError(f"weight must be >= 1, got {self.weight}")
        if self.time_limit_s is not None and not self.time_limit_s > 0:
            raise PlannerError(f"time limit must be > 0 seconds, got {self.time_limit_s}")

    @property
    def heuristic_name(self) -> str:
        """The heuristic actually used: uniform-cost search uses none (``blind``)."""
        return "blind" if self.search == "ucs" else self.heuristic


class PlanStatus(Enum):
    """How a search call ended."""

    SOLVED = "solved"
    UNSOLVABLE = "unsolvable"
    TIMEOUT = "timeout"


@dataclass(frozen=True)
class Plan:
    """A validated plan.

    Attributes:
        operators: The plan's steps.
        cost: Sum of the steps' costs.
        phi: Feature score of the constructions it makes.
        indices: The steps' indices into ``Task.operators``.

    """

    operators: tuple[Operator, ...]
    cost: float
    phi: float = 0.0
    indices: tuple[int, ...] = ()

    @property
    def steps(self) -> list[str]:
        """The steps as PDDL labels, e.g. ``(join-flip obj5 obj7)``."""
        return [op.label for op in self.operators]

    def __len__(self) -> int:
        """Return the number of steps."""
        return len(self.operators)


@dataclass(frozen=True)
class PlanResult:
    """The outcome of one search call.

    Attributes:
        status: Solved, unsolvable (space exhausted) or timeout.
        plan: The plan when solved.
        expanded: Nodes expanded.
        generated: Nodes generated.
        evaluated: Heuristic evaluations.
        seconds: Wall time of the search.

    """

    status: PlanStatus
    plan: Plan | None
    expanded: int
    generated: int
    evaluated: int
    seconds: float

    def __post_init__(self) -> None:
        """Check that a plan is present exactly when solved."""
        if (self.plan is not None) != (self.status is PlanStatus.SOLVED):
            must = "must" if self.status is PlanStatus.SOLVED else "must not"
            raise ValueError(f"a {self.status.value} result {must} carry a plan")


def validate_plan(task: Task, operators: tuple[Operator, ...]) -> None:
    """Replay ``operators`` from the initial state and check that the goal holds at the end.

    Raises:
        PlannerError: A step is not applicable, or the goal does not hold at the end.

    """
    state = task.initial_state
    for step, op in enumerate(operators, start=1):
        if not op.applicable(state):
            raise PlannerError(f"invalid plan: step {step} {op.label} is not applicable")
        state = op.apply(state)
    if not task.is_goal(state):
        raise PlannerError("invalid plan: the goal does not hold after the last step")


class _ZeroHeuristic:
    """h = 0 everywhere: uniform-cost search orders by g alone."""

    def __call__(self, node: SearchNode) -> float:
        return 0.0


def _priority(config: SearchConfig) -> Priority:
    """Return the ordering of the configured best-first search."""
    use_phi = config.use_phi
    if config.search == "astar":
        return astar_priority(use_phi)
    if config.search == "wastar":
        return weighted_astar_priority(config.weight, use_phi)
    if config.search == "gbfs":
        return greedy_priority(use_phi)
    return uniform_cost_priority(use_phi)


def run_search(space: SearchSpace, heuristic: Heuristic, config: SearchConfig) -> PlanResult:
    """Run the configured search on ``space`` and validate the plan it finds.

    Args:
        space: Successor generation (with the feature scores of allowed constructions).
        heuristic: The heuristic built for ``space.task`` and its disabled operators.
        config: Which search, and its parameters.

    Returns:
        The result with statistics; a found plan has been replayed to the goal.

    """
    stats = SearchStatistics()
    deadline = Deadline(config.time_limit_s)
    goal: SearchNode | None
    if config.search == "ehc":
        helpful = getattr(heuristic, "helpful_actions", None)
        goal = enforced_hill_climbing(space, heuristic, stats, helpful, deadline)
        if goal is None and not deadline.expired:
            # EHC is incomplete; like FF, fall back to a complete greedy best-first search so
            # that "no plan" means the space is exhausted.
            goal = best_first_search(
                space, heuristic, greedy_priority(config.use_phi), stats, deadline
            )
    else:
        h = _ZeroHeuristic() if config.search == "ucs" else heuristic
        goal = best_first_search(space, h, _priority(config), stats, deadline)
    stats.stop()
    plan = None
    if goal is not None:
        path = tuple(goal.path())
        ops = tuple(space.task.operators[i] for i in path)
        validate_plan(space.task, ops)
        plan = Plan(ops, math.fsum(op.cost for op in ops), goal.phi, path)
        status = PlanStatus.SOLVED
    else:
        status = PlanStatus.TIMEOUT if deadline.expired else PlanStatus.UNSOLVABLE
    return PlanResult(status, plan, stats.expanded, stats.generated, stats.evaluated, stats.seconds)
