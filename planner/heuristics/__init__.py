"""Heuristics for grounded STRIPS tasks."""

from __future__ import annotations

from toolsmith.planner.errors import PlannerError
from toolsmith.planner.heuristics.base import Heuristic, HeuristicFactory
from toolsmith.planner.heuristics.blind import BlindHeuristic
from toolsmith.planner.heuristics.landmarks import LandmarkCountHeuristic
from toolsmith.planner.heuristics.lm_cut import LMCutHeuristic
from toolsmith.planner.heuristics.relaxation import FFHeuristic, HAddHeuristic, HMaxHeuristic
from toolsmith.planner.task import Task

HEURISTICS: dict[str, HeuristicFactory] = {
    "blind": BlindHeuristic,
    "hmax": HMaxHeuristic,
    "hadd": HAddHeuristic,
    "ff": FFHeuristic,
    "lmcount": LandmarkCountHeuristic,
    "lmcut": LMCutHeuristic,
}

__all__ = [
    "HEURISTICS",
    "BlindHeuristic",
    "FFHeuristic",
    "HAddHeuristic",
    "HMaxHeuristic",
    "Heuristic",
    "HeuristicFactory",
    "LMCutHeuristic",
    "LandmarkCountHeuristic",
    "make_heuristic",
]


def make_heuristic(name: str, task: Task, disabled: frozenset[int] = frozenset()) -> Heuristic:
    """Build the heuristic registered as ``name`` for ``task``.

    Args:
        name: A key of :data:`HEURISTICS`.
        task: The grounded task.
        disabled: Indices of operators the heuristic treats as absent.

    Returns:
        The heuristic, ready to evaluate nodes.

    Raises:
        PlannerError: If ``name`` is not registered; the message lists the valid names.

    """
    factory = HEURISTICS.get(name)
    if factory is None:
        valid = ", ".join(sorted(HEURISTICS))
        raise PlannerError(f"unknown heuristic {name!r} (known: {valid})")
    return factory(task, disabled)
