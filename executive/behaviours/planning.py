"""The Plan phase and plan repair: search with FGS, ask the operator, repair after a failure.

:class:`PlanOrRepair` sits after the plan subtree in the priority selector, so it runs when
there is no plan yet or the current one failed. After a failure it first repairs
(:class:`~executive.behaviours.repair.Repair`: release, look again, then give the pair up or,
after an execution failure with retries left, clear the way and start the same plan again).
Then it searches from that state with every failed construction excluded (the planner escalates
to trust = false itself when the trusted ones run out), shows the operator the proposal and acts
on the decision: approve publishes the plan (the runner swaps its subtree in), veto records the
pair as a ``vetoed`` attempt and searches again next tick, edit builds the operator's pair if it
is a legal construction (else it is a veto, with the reason), abort stops the run.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

from toolsmith.executive import blackboard_keys as keys
from toolsmith.executive.behaviours.base import ExecutiveBehaviour, Status
from toolsmith.executive.behaviours.records import CurrentPlan, SearchRecord
from toolsmith.executive.behaviours.repair import Repair
from toolsmith.executive.operator import Decision, Proposal
from toolsmith.executive.plan_mapping import (
    PlanStep,
    construction_index,
    map_plan,
    map_step,
    replace_construction,
    replays,
)
from toolsmith.planner.construction import Outcome
from toolsmith.planner.rankings import rerank
from toolsmith.planner.replanning import Attempt, FeatureGuidedPlanner

if TYPE_CHECKING:
    from toolsmith.executive.live_scores import LiveScoreSource

TOP_CANDIDATES = 20
"""How many ranked constructions the trace's ``scores`` event lists."""


class PlanOrRepair(ExecutiveBehaviour):
    """Plan the first attempt, or repair a failed one and plan the next."""

    reads = (keys.SCORES, keys.PROP_AREAS)
    writes = (
        keys.SCENE,
        keys.STATE,
        keys.PLAN,
        keys.FAILURE,
        keys.ATTEMPTS,
        keys.EXHAUSTED,
        keys.ABORT,
        keys.EXPANDED,
        keys.SEARCHES,
        keys.PROP_READINGS,
    )

    def __init__(self, name: str = "Plan or repair") -> None:
        super().__init__(name)
        self.planner: FeatureGuidedPlanner | None = None
        self._repair: Repair | None = None
        self._searches = 0
        self._published = 0

    def current_phase(self) -> str:
        """``plan`` for the first search, ``replan`` for the repair and every later search."""
        return "plan" if self._searches == 0 and self._repair is None else "replan"

    def poll(self) -> Status:
        """Repair, or search and review; FAILURE while there are no scores or no candidates."""
        # A plan can fail while this behaviour is still RUNNING from publishing it (the selector
        # stops a lower-priority child only when a higher one runs), so look every tick.
        if self._repair is None and self.bb.get(keys.FAILURE) is not None:
            self._repair = Repair(self)
        if self._repair is not None:
            if self._repair.poll():
                self._repair = None
            return Status.RUNNING
        scores: LiveScoreSource | None = self.bb.get(keys.SCORES)
        if scores is None:
            self.feedback_message = "waiting for the scores"
            return Status.FAILURE
        if self.bb.get(keys.EXHAUSTED):
            return Status.FAILURE
        if self.planner is None:
            self.planner = self._make_planner(scores)
        return self._propose(self.planner)

    def terminate(self, new_status: Status) -> None:
        """Stop a repair's motion that is still running (an abort)."""
        if self._repair is not None and new_status == Status.INVALID:
            self._repair.stop()
            self._repair = None

    def _make_planner(self, scores: LiveScoreSource) -> FeatureGuidedPlanner:
        """Build the planner over the live scores and trace the ranked constructions."""
        services = self.services
        grounded, settings = services.grounded, services.settings
        planner = FeatureGuidedPlanner(
            grounded.task, settings.search, scores, grounded.binding, escalate=settings.escalate
        )
        if settings.ranking is not None:
            planner.candidates = rerank(planner.candidates, settings.ranking)
        ranked = sorted(
            planner.candidates.values(),
            key=lambda c: (-c.score, -c.shape_score, c.action_part, c.handle),
        )
        services.trace.emit(
            "scores",
            stage="candidates",
            candidates=len(ranked),
            rejected=len(planner.rejected),
            top=[
                {
                    "tool": c.tool,
                    "action_part": c.action_part,
                    "handle": c.handle,
                    "phi": c.score,
                    "shape": c.shape_score,
                }
                for c in ranked[:TOP_CANDIDATES]
            ],
        )
        return planner

    def _propose(self, planner: FeatureGuidedPlanner) -> Status:
        """Search from the believed state and put the proposal to the operator."""
        services = self.services
        state: int = self.bb.get(keys.STATE)
        attempt = planner.next_plan(start=state)
        self._searches += 1
        result = attempt.result
        self.bb.set(keys.EXPANDED, self.bb.get(keys.EXPANDED) + result.expanded)
        n = len(self.bb.get(keys.ATTEMPTS)) + 1
        steps = self._steps(attempt)
        self._record_search(
            SearchRecord(n, result.status.value, len(steps), result.expanded, result.seconds),
            steps,
            attempt.trust,
            attempt.phi,
        )
        if result.plan is None:
            self.bb.set(keys.EXHAUSTED, True)
            self.feedback_message = f"no plan: {result.status.value}"
            return Status.FAILURE
        plan = CurrentPlan(n, steps, attempt.op, attempt.construction, result.expanded)
        if plan.construction is None:
            return self._adopt(plan)
        decision = services.operator.review(Proposal(n, plan.construction))
        return self._decide(decision, plan, attempt, state)

    def _record_search(
        self, search: SearchRecord, steps: tuple[PlanStep, ...], trust: bool, phi: float | None
    ) -> None:
        """Keep a search (or an edited plan) on the blackboard and trace it as a ``plan`` event."""
        seconds = round(search.seconds, 6)
        kept = SearchRecord(search.n, search.status, search.actions, search.expanded, seconds)
        self.bb.set(keys.SEARCHES, (*self.bb.get(keys.SEARCHES), kept))
        self.services.trace.emit(
            "plan",
            n=kept.n,
            status=kept.status,
            actions=[s.label for s in steps],
            trust=trust,
            phi=phi,
            expanded=kept.expanded,
            seconds=kept.seconds,
        )

    def _steps(self, attempt: Attempt) -> tuple[PlanStep, ...]:
        """The plan's steps (none without a plan)."""
        plan = attempt.result.plan
        if plan is None:
            return ()
        grounded = self.services.grounded
        return map_plan(plan, grounded.task, grounded.binding, grounded.uses)

    def _decide(
        self, decision: Decision, plan: CurrentPlan, attempt: Attempt, state: int
    ) -> Status:
        """Act on the operator's decision."""
        if decision.verdict == "approve":
            return self._adopt(plan)
        if decision.verdict == "abort":
            self.bb.set(keys.ABORT, True)
            self.feedback_message = "the operator aborted"
            return Status.RUNNING
        if decision.verdict == "veto":
            return self._veto(plan, "vetoed by the operator")
        edited = self._edited(decision, plan, attempt, state)
        if isinstance(edited, str):
            return self._veto(plan, edited)
        built = edited.construction
        assert built is not None
        search = SearchRecord(edited.n, "edited", len(edited.steps), 0, 0.0)
        self._record_search(search, edited.steps, built.trust, built.phi)
        return self._adopt(edited)

    def _adopt(self, plan: CurrentPlan) -> Status:
        """Publish the plan; the runner swaps its subtree in before the next tick."""
        self.publish(plan)
        self.feedback_message = f"plan {plan.n}: {' '.join(s.label for s in plan.steps)}"
        return Status.RUNNING

    def publish(self, plan: CurrentPlan) -> None:
        """Put ``plan`` on the blackboard with the next publication number (its subtree's key)."""
        self._published += 1
        self.bb.set(keys.PLAN, dataclasses.replace(plan, publication=self._published))

    def _veto(self, plan: CurrentPlan, reason: str) -> Status:
        """Record the proposed pair as failed (``vetoed``) and search again next tick."""
        assert self.planner is not None and plan.op is not None
        self.planner.record_failure(plan.op)
        self.record_attempt(plan, Outcome.VETOED, reason)
        self.feedback_message = reason
        return Status.RUNNING

    def _edited(
        self, decision: Decision, plan: CurrentPlan, attempt: Attempt, state: int
    ) -> CurrentPlan | str:
        """Return the plan with the operator's pair, or why that pair cannot be built."""
        grounded, planner = self.services.grounded, self.planner
        built, found = plan.construction, attempt.result.plan
        assert built is not None and planner is not None and found is not None
        part, handle = decision.action_part or "", decision.handle or ""
        objects = list(grounded.binding.values())
        for role, name in (("action part", part), ("handle", handle)):
            if name not in objects:
                return f"edit: {role} {name!r} is not on the table (objects: {', '.join(objects)})"
        if part == handle:
            return f"edit: the action part and the handle are both {part!r}"
        part_symbol, handle_symbol = grounded.symbol_of(part), grounded.symbol_of(handle)
        assert part_symbol is not None and handle_symbol is not None
        op = construction_index(grounded.task, built.tool, part_symbol, handle_symbol)
        if op is None:
            label = dataclasses.replace(built, action_part=part, handle=handle).label
            return f"edit: {label} is not a construction of the domain"
        if op in planner.failed:
            return f"edit: {part} with {handle} has already failed"
        indices = replace_construction(grounded.task, found.indices, op)
        if not replays(grounded.task, state, indices):
            return f"edit: the plan with {part} and {handle} does not reach the goal"
        steps = tuple(map_step(grounded.task, i, grounded.binding, grounded.uses) for i in indices)
        construction = planner.construction_of(op, built.trust)
        return CurrentPlan(plan.n, steps, op, construction, plan.expanded)
