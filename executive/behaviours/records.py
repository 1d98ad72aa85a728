"""What the executive's behaviours leave on the blackboard: plans, failures, attempts, outcomes."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from toolsmith.executive.plan_mapping import JOIN, PlanStep
from toolsmith.planner.construction import Construction, Outcome

RUN_ENDS = ("success", "aborted", "timeout", "budget", "exhausted", "perception_failed", "failed")
"""Why a run stopped (``failed``: the tree failed for a reason no guard names)."""


@dataclass(frozen=True)
class CurrentPlan:
    """The plan the executive runs now (its subtree is in the tree).

    Attributes:
        n: The attempt number (from 1); the plan subtree's behaviours carry it in their names.
        steps: The plan's steps.
        op: The construction operator's index, or None when the plan builds nothing.
        construction: What the plan builds (with the trust and score it was proposed with), or
            None when it builds nothing.
        expanded: Nodes the search expanded.
        retry: How many times the plan has been started again after an execution failure
            (0 the first time); the skills try another grasp on each (their ``variant``).
        pending: On a retry, the execution failure it recovers from: the attempt's record if
            the run ends before the retry does.
        publication: Which plan the executive published, counting from 1 (every new plan
            and every retry gets a new one; the runner swaps the subtree in by it).
    """

    n: int
    steps: tuple[PlanStep, ...]
    op: int | None
    construction: Construction | None
    expanded: int = 0
    retry: int = 0
    pending: ActionFailure | None = None
    publication: int = 0

    def __post_init__(self) -> None:
        """Check that a construction comes with its operator and join step.

        Raises:
            ValueError: A construction without an operator or a join step, or the reverse.
        """
        if (self.construction is None) != (self.op is None) or (self.construction is None) != (
            self.join_step is None
        ):
            raise ValueError(f"plan {self.n}: a construction needs its operator and join step")
        if self.retry < 0:
            raise ValueError(f"plan {self.n}: retry must be >= 0, got {self.retry}")

    @property
    def join_step(self) -> PlanStep | None:
        """The plan's join step, or None."""
        joins = [s for s in self.steps if s.kind == JOIN]
        return joins[-1] if joins else None


@dataclass(frozen=True)
class SearchRecord:
    """One search of the run, as the planner reported it.

    Attributes:
        n: The attempt number it searched for.
        status: The search's status (``solved``, ``unsolvable``, ``timeout``), or ``edited``
            for a plan the operator edited (no search ran).
        actions: Steps of the plan found (0 without one).
        expanded: Nodes it expanded.
        seconds: Its wall-clock time, s, rounded to microseconds as the trace writes it.
    """

    n: int
    status: str
    actions: int
    expanded: int
    seconds: float


@dataclass(frozen=True)
class AttemptRecord:
    """One construction attempt and how it ended.

    Attributes:
        n: The attempt number, from 1.
        construction: What was built (tool, action part, handle, trust, phi).
        outcome: How it ended.
        reason: What happened, for people.
        measured: What the skills measured (units in the names).
        t_sim: Simulated time of the run when it ended, s.
        t_wall: Wall time of the run when it ended, s.
        op: The construction operator's index, or None.
        kind: A failed attempt's kind (:data:`executive.failures.KINDS`: rule, construction,
            execution, vetoed); empty for a success.
        recoveries: Times the plan was started again after an execution failure before it
            ended this way.
    """

    n: int
    construction: Construction
    outcome: Outcome
    reason: str
    measured: Mapping[str, float] = field(default_factory=dict)
    t_sim: float = 0.0
    t_wall: float = 0.0
    op: int | None = None
    kind: str = ""
    recoveries: int = 0

    def __post_init__(self) -> None:
        """Check the outcome; freeze the measurements.

        Raises:
            ValueError: An outcome that is not one of :class:`Outcome`.
        """
        if self.outcome not in Outcome.__members__.values():
            known = ", ".join(o.value for o in Outcome)
            raise ValueError(f"attempt outcome {self.outcome!r} (known: {known})")
        object.__setattr__(self, "outcome", Outcome(self.outcome))
        object.__setattr__(self, "measured", MappingProxyType(dict(self.measured)))

    @property
    def failed(self) -> bool:
        """Whether the attempt did not succeed (a veto counts as a failed attempt)."""
        return self.outcome is not Outcome.SUCCESS

    def event(self) -> dict[str, object]:
        """Return the trace's ``attempt`` event fields (the trace adds its own ``t_wall``)."""
        built = self.construction
        return {
            "n": self.n,
            "tool": built.tool,
            "action_part": built.action_part,
            "handle": built.handle,
            "trust": built.trust,
            "phi": built.phi,
            "outcome": self.outcome.value,
            "reason": self.reason,
            "measured": dict(self.measured),
            "t_sim": round(self.t_sim, 4),
            "kind": self.kind,
            "recoveries": self.recoveries,
        }


@dataclass(frozen=True)
class ActionFailure:
    """A plan step that failed; the plan is repaired before anything else runs.

    Attributes:
        n: The attempt whose plan failed.
        step: The step's label.
        outcome: :attr:`Outcome.ATTACH_FAILED` or :attr:`Outcome.USE_FAILED`.
        reason: Why.
        kind: What it says about the pair (:data:`executive.failures.KINDS`).
        recover: Whether the repair starts the same plan again (an execution failure with
            retries left) instead of recording the attempt and planning the next.
        measured: What the failing skill measured.
    """

    n: int
    step: str
    outcome: Outcome
    reason: str
    kind: str = "construction"
    recover: bool = False
    measured: Mapping[str, float] = field(default_factory=dict)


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
