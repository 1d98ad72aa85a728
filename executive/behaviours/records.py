"""What the executive's behaviours leave on the blackboard: plans, failures, attempts, outcomes."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from toolsmith.executive.plan_mapping import JOIN, PlanStep

OUTCOMES = ("success", "attach_failed", "use_failed", "vetoed")
"""How a construction attempt ended (the trace's ``attempt.outcome``)."""

RUN_ENDS = ("success", "aborted", "timeout", "budget", "exhausted", "perception_failed", "failed")
"""Why a run stopped (``failed``: the tree failed for a reason no guard names)."""


@dataclass(frozen=True)
class CurrentPlan:
    """The plan the executive runs now (its subtree is in the tree).

    Attributes:
        n: The attempt number (from 1); the plan subtree's behaviours carry it in their names.
        steps: The plan's steps.
        op: The construction operator's index, or None when the plan builds nothing.
        trust: Whether the planner trusted the sensors for it.
        phi: The score it was ranked by (None without one).
        expanded: Nodes the search expanded.
    """

    n: int
    steps: tuple[PlanStep, ...]
    op: int | None
    trust: bool
    phi: float | None
    expanded: int = 0

    @property
    def construction(self) -> PlanStep | None:
        """The plan's join step, or None."""
        joins = [s for s in self.steps if s.kind == JOIN]
        return joins[-1] if joins else None


@dataclass(frozen=True)
class AttemptRecord:
    """One construction attempt and how it ended.

    Attributes:
        n: The attempt number, from 1.
        tool: The tool-use action it builds for.
        action_part: The action part.
        handle: The handle.
        trust: Whether the sensors were trusted.
        phi: The score it was ranked by, or None.
        outcome: One of :data:`OUTCOMES`.
        reason: What happened, for people.
        measured: What the skills measured (units in the names).
        t_sim: Simulated time of the run when it ended, s.
        t_wall: Wall time of the run when it ended, s.
        op: The construction operator's index, or None.
    """

    n: int
    tool: str
    action_part: str
    handle: str
    trust: bool
    phi: float | None
    outcome: str
    reason: str
    measured: Mapping[str, float] = field(default_factory=dict)
    t_sim: float = 0.0
    t_wall: float = 0.0
    op: int | None = None

    def __post_init__(self) -> None:
        """Check the outcome; freeze the measurements."""
        if self.outcome not in OUTCOMES:
            raise ValueError(f"attempt outcome {self.outcome!r} (known: {', '.join(OUTCOMES)})")
        object.__setattr__(self, "measured", MappingProxyType(dict(self.measured)))

    @property
    def failed(self) -> bool:
        """Whether the attempt did not succeed (a veto counts as a failed attempt)."""
        return self.outcome != "success"

    def event(self) -> dict[str, object]:
        """Return the trace's ``attempt`` event fields (the trace adds its own ``t_wall``)."""
        return {
            "n": self.n,
            "tool": self.tool,
            "action_part": self.action_part,
            "handle": self.handle,
            "trust": self.trust,
            "phi": self.phi,
            "outcome": self.outcome,
            "reason": self.reason,
            "measured": dict(self.measured),
            "t_sim": round(self.t_sim, 4),
        }


@dataclass(frozen=True)
class ActionFailure:
    """A plan step that failed; the plan is repaired before anything else runs.

    Attributes:
        n: The attempt whose plan failed.
        step: The step's label.
        outcome: ``attach_failed`` or ``use_failed``.
        reason: Why.
    """

    n: int
    step: str
    outcome: str
    reason: str


@dataclass(frozen=True)
class RunOutcome:
    """Why the run stopped.

    Attributes:
        kind: One of :data:`RUN_ENDS`.
        reason: One sentence for people.
    """

    kind: str
    reason: str

    def __post_init__(self) -> None:
        """Check the kind."""
        if self.kind not in RUN_ENDS:
            raise ValueError(f"run end {self.kind!r} (known: {', '.join(RUN_ENDS)})")


def failed_count(attempts: tuple[AttemptRecord, ...]) -> int:
    """Return how many attempts failed (vetoes included)."""
    return sum(1 for a in attempts if a.failed)
