"""The plan subtree's behaviours: its gate, the physical steps and the symbolic steps.

A plan subtree is a memory sequence: :class:`IsPlanCurrent` first (so a failed plan is not
restarted when the selector ticks it again), then one behaviour per plan step.
:class:`RunSkillStep` runs a join or a use through the robot's skill;
:class:`ApplySymbolicStep` applies a symbolic operator. After either, the step's
:class:`~executive.monitor.ExpectedFactsMonitor` compares the operator's effects with the state
the world reports; a failed skill or a mismatch marks the plan failed
(:data:`~executive.blackboard_keys.FAILURE`) and records the attempt (unless it is an execution
failure the repair will retry: it is recorded when the retries end), and the selector's repair
behaviour takes over.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

from toolsmith.executive import blackboard_keys as keys
from toolsmith.executive.behaviours.base import ExecutiveBehaviour, Status
from toolsmith.executive.behaviours.records import ActionFailure, CurrentPlan
from toolsmith.executive.behaviours.stepping import SkillRunner
from toolsmith.executive.failures import classify
from toolsmith.executive.monitor import ExpectedFactsMonitor
from toolsmith.executive.plan_mapping import JOIN, SYMBOLIC, USE, PlanStep
from toolsmith.planner.construction import Outcome


class IsPlanCurrent(ExecutiveBehaviour):
    """Is plan ``n`` still the plan to run (not replaced, no failure waiting for repair)?"""

    reads = (keys.PLAN, keys.FAILURE)

    def __init__(self, n: int, retry: int = 0, publication: int = 0) -> None:
        super().__init__(f"Plan {n}{retry_suffix(retry)} current?")
        self.n = n
        self.retry = retry
        self.publication = publication

    def poll(self) -> Status:
        """SUCCESS while this plan (this publication of it) is current and nothing failed."""
        plan: CurrentPlan | None = self.bb.get(keys.PLAN)
        current = (
            plan is not None
            and plan.publication == self.publication
            and self.bb.get(keys.FAILURE) is None
        )
        return Status.SUCCESS if current else Status.FAILURE


def retry_suffix(retry: int) -> str:
    """Return what the names of a plan's behaviours add on its ``retry``-th try ("" first)."""
    return f" (retry {retry})" if retry else ""


class _PlanStepBehaviour(ExecutiveBehaviour):
    """What the physical and symbolic steps share: judging the outcome, recording attempts."""

    reads: ClassVar[tuple[str, ...]] = (keys.PLAN,)
    writes = (keys.STATE, keys.FAILURE, keys.ATTEMPTS)

    def __init__(self, n: int, position: int, step: PlanStep, last: bool, retry: int = 0) -> None:
        super().__init__(f"{n}.{position}{retry_suffix(retry)} {step.label}")
        self.n = n
        self.step = step
        self.last = last

    def _judge(self, expected: int, measured: Mapping[str, float], what: str) -> Status:
        """Compare the operator's effects with what the world reports after it."""
        services = self.services
        task = services.grounded.task
        reported = services.world_facts.reported(expected)
        monitor = ExpectedFactsMonitor.for_operator(task, task.operators[self.step.index])
        if monitor.step(reported):
            missing = ", ".join(monitor.mismatches(reported))
            reason = f"{what}, but the world does not report {missing}"
            return self._fail(reported, reason, measured)
        self.bb.set(keys.STATE, reported)
        self.feedback_message = what
        if self.last:
            self._record(Outcome.SUCCESS, what, measured)
        return Status.SUCCESS

    def _fail(self, state: int, reason: str, measured: Mapping[str, float]) -> Status:
        """Mark the plan failed and answer FAILURE; record the attempt unless it is retried.

        An execution failure (:func:`executive.failures.classify`) of a plan that has retries
        left (``ExecutiveSettings.recoveries``) is not an attempt yet: the repair starts the
        plan again (:class:`executive.behaviours.planning.PlanOrRepair`).
        """
        outcome = self._failure_outcome()
        failure = classify(outcome, reason)
        plan: CurrentPlan | None = self.bb.get(keys.PLAN)
        recover = (
            failure.execution
            and plan is not None
            and plan.construction is not None
            and plan.retry < self.services.settings.recoveries
        )
        self.bb.set(keys.STATE, state)
        self.bb.set(
            keys.FAILURE,
            ActionFailure(
                self.n, self.step.label, outcome, reason, failure.kind, recover, dict(measured)
            ),
        )
        if not recover:
            self._record(outcome, reason, measured, failure.kind)
        self.feedback_message = reason
        return Status.FAILURE

    def _failure_outcome(self) -> Outcome:
        """A failed join, or a tool that came apart, is a construction failure."""
        if self.step.kind == JOIN or self.services.robot.came_apart():
            return Outcome.ATTACH_FAILED
        return Outcome.USE_FAILED

    def _record(
        self, outcome: Outcome, reason: str, measured: Mapping[str, float], kind: str = ""
    ) -> None:
        """Record the current plan's attempt (nothing when it builds no tool)."""
        plan: CurrentPlan | None = self.bb.get(keys.PLAN)
        if plan is not None:
            self.record_attempt(plan, outcome, reason, measured, kind)


class RunSkillStep(_PlanStepBehaviour):
    """Run a join or a use with the robot's skill, then check its effects in the world.

    The skill aims at the objects as last perceived (the scene on the blackboard).
    """

    reads = (*_PlanStepBehaviour.reads, keys.SCENE, keys.SUPPORT, keys.PROP_READINGS)

    def __init__(self, n: int, position: int, step: PlanStep, last: bool, retry: int = 0) -> None:
        if step.kind not in (JOIN, USE):
            raise ValueError(f"{step.label}: not a physical step (kind {step.kind})")
        super().__init__(n, position, step, last, retry)
        self._runner: SkillRunner | None = None

    def current_phase(self) -> str:
        """``join`` or ``use``."""
        return self.step.kind

    def initialise(self) -> None:
        """Start the skill (another variant of it when the plan is a retry)."""
        plan: CurrentPlan | None = self.bb.get(keys.PLAN)
        variant = plan.retry if plan is not None else 0
        bb = self.bb
        self.services.robot.believe(
            bb.get(keys.SCENE) or {}, bb.get(keys.SUPPORT), bb.get(keys.PROP_READINGS)
        )
        self._runner = SkillRunner(self.services.robot.skill(self.step, variant), self.services)

    def poll(self) -> Status:
        """Step the skill; judge its result once it is done."""
        assert self._runner is not None
        result = self._runner.poll()
        if result is None:
            self.feedback_message = f"{self.step.kind} running"
            return Status.RUNNING
        believed: int = self.bb.get(keys.STATE)
        timed_out = self._runner.timed_out
        self._runner = None
        if not result.success:
            limit = self.services.settings.action_timeout_s
            reason = f"timed out after {limit:g} s: {result.reason}" if timed_out else result.reason
            state = self.services.world_facts.reported(believed)
            return self._fail(state, reason, result.measured)
        op = self.services.grounded.task.operators[self.step.index]
        return self._judge(op.apply(believed), result.measured, result.reason)

    def terminate(self, new_status: Status) -> None:
        """Stop the motion smoothly when interrupted (an abort, a timeout of the run)."""
        if self._runner is not None:
            self._runner.stop()
            self._runner = None


class ApplySymbolicStep(_PlanStepBehaviour):
    """Apply a symbolic operator to the believed state after checking its preconditions."""

    def __init__(self, n: int, position: int, step: PlanStep, last: bool, retry: int = 0) -> None:
        if step.kind != SYMBOLIC:
            raise ValueError(f"{step.label}: not a symbolic step (kind {step.kind})")
        super().__init__(n, position, step, last, retry)

    def poll(self) -> Status:
        """Apply the operator, or fail when its preconditions do not hold."""
        task = self.services.grounded.task
        op = task.operators[self.step.index]
        believed = self.services.world_facts.reported(self.bb.get(keys.STATE))
        if not op.applicable(believed):
            missing = [task.facts[f] for f in op.pre if not believed >> f & 1]
            present = [task.facts[f] for f in op.neg if believed >> f & 1]
            reason = f"preconditions do not hold: missing {missing}, present {present}"
            return self._fail(believed, reason, {})
        return self._judge(op.apply(believed), {}, f"applied {self.step.label}")
