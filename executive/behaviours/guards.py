"""The priority selector's guards: questions that end the run when their answer is yes.

Each guard answers FAILURE while its condition does not hold (the selector goes on to the next
child); when it holds, the guard writes why the run stops
(:data:`~executive.blackboard_keys.OUTCOME`) and answers SUCCESS, which ends the selector. The
run's verdict is then :class:`IsTaskDone`'s. :class:`Idle` keeps the selector running while
there is nothing to do (the data is still being gathered).
"""

from __future__ import annotations

from toolsmith.executive import blackboard_keys as keys
from toolsmith.executive.behaviours.base import ExecutiveBehaviour, Status
from toolsmith.executive.behaviours.records import (
    ActionFailure,
    CurrentPlan,
    RunOutcome,
    failed_count,
)


class _Guard(ExecutiveBehaviour):
    """A question: FAILURE while the condition does not hold, else SUCCESS with an outcome."""

    def poll(self) -> Status:
        """Stop the run (SUCCESS) when :meth:`check` gives an outcome."""
        outcome = self.check()
        if outcome is None:
            return Status.FAILURE
        if self.bb.get(keys.OUTCOME) is None:
            self.bb.set(keys.OUTCOME, outcome)
        self.feedback_message = outcome.reason
        return Status.SUCCESS

    def check(self) -> RunOutcome | None:
        """Return why the run stops, or None to go on."""
        raise NotImplementedError


class IsAbortRequested(_Guard):
    """Has the operator (or Ctrl-C) asked to stop?"""

    reads = (keys.ABORT,)
    writes = (keys.OUTCOME,)

    def __init__(self, name: str = "Abort requested?") -> None:
        super().__init__(name)

    def check(self) -> RunOutcome | None:
        """Poll the operator once a tick, and the Ctrl-C flag."""
        services = self.services
        if services.interrupted:
            return RunOutcome(
                "aborted", f"interrupted ({services.interrupted_by}); motion stopped smoothly"
            )
        if self.bb.get(keys.ABORT) or services.operator.abort_requested():
            return RunOutcome("aborted", "the operator aborted the run; motion stopped smoothly")
        return None


class IsRunTimedOut(_Guard):
    """Has the run used up its wall-clock time?"""

    writes = (keys.OUTCOME,)

    def __init__(self, name: str = "Run timed out?") -> None:
        super().__init__(name)

    def check(self) -> RunOutcome | None:
        """Compare the run's wall time with the limit."""
        limit = self.services.settings.run_timeout_s
        if self.services.clock.wall_s() < limit:
            return None
        return RunOutcome("timeout", f"the run took longer than {limit:g} s")


class IsBudgetSpent(_Guard):
    """Have as many attempts failed as the budget allows (and is the last one repaired)?"""

    reads = (keys.ATTEMPTS, keys.FAILURE)
    writes = (keys.OUTCOME,)

    def __init__(self, name: str = "Budget spent?") -> None:
        super().__init__(name)

    def check(self) -> RunOutcome | None:
        """Count the failed attempts once the last failure's repair is done."""
        budget = self.services.settings.budget
        failed = failed_count(self.bb.get(keys.ATTEMPTS))
        if budget is None or failed < budget or self.bb.get(keys.FAILURE) is not None:
            return None
        return RunOutcome("budget", f"{failed} failed attempts: the budget of {budget} is spent")


class IsGoalReached(_Guard):
    """Does the believed state (confirmed by the world after each action) satisfy the goal?"""

    reads = (keys.STATE,)
    writes = (keys.OUTCOME,)

    def __init__(self, name: str = "Goal reached?") -> None:
        super().__init__(name)

    def check(self) -> RunOutcome | None:
        """Test the goal on the believed state."""
        if not self.services.grounded.task.is_goal(self.bb.get(keys.STATE)):
            return None
        return RunOutcome("success", f"the {self.services.grounded.tool} task is done")


class IsExhausted(_Guard):
    """Has the planner run out of constructions (trusted and, with escalation, rejected)?"""

    reads = (keys.EXHAUSTED, keys.FAILURE)
    writes = (keys.OUTCOME,)

    def __init__(self, name: str = "No candidate left?") -> None:
        super().__init__(name)

    def check(self) -> RunOutcome | None:
        """Read the planner's verdict."""
        if not self.bb.get(keys.EXHAUSTED) or self.bb.get(keys.FAILURE) is not None:
            return None
        return RunOutcome("exhausted", "no construction is left to try")


class IsTaskDone(ExecutiveBehaviour):
    """The run's verdict: SUCCESS when the goal holds, else FAILURE with the reason.

    A run that ends while an execution failure is being recovered from (a timeout or an abort
    during the release, the move or the retry) records that attempt first, as failed with its
    last failure: an attempt is never lost because its recovery did not finish.
    """

    reads = (keys.STATE, keys.PLAN, keys.FAILURE)
    writes = (keys.OUTCOME, keys.ATTEMPTS)

    def __init__(self, name: str = "Task done?") -> None:
        super().__init__(name)

    def poll(self) -> Status:
        """Record an unfinished recovery's attempt; check the goal; say why not."""
        self._record_pending()
        grounded = self.services.grounded
        outcome = self.bb.get(keys.OUTCOME)
        if grounded.task.is_goal(self.bb.get(keys.STATE)):
            if outcome is None or outcome.kind != "success":
                done = RunOutcome("success", f"the {grounded.tool} task is done")
                self.bb.set(keys.OUTCOME, done)
            return Status.SUCCESS
        self.feedback_message = outcome.reason if outcome is not None else "the goal does not hold"
        return Status.FAILURE

    def _record_pending(self) -> None:
        """Record the current plan's attempt when an execution failure of it is unresolved."""
        plan: CurrentPlan | None = self.bb.get(keys.PLAN)
        if plan is None or any(a.n == plan.n for a in self.bb.get(keys.ATTEMPTS)):
            return
        failure: ActionFailure | None = self.bb.get(keys.FAILURE)
        if failure is None or not failure.recover:
            failure = plan.pending
        if failure is not None:
            self.record_attempt(plan, failure.outcome, failure.reason, failure.measured,
                                failure.kind)  # fmt: skip


class Idle(ExecutiveBehaviour):
    """Nothing to do yet (the data branch is still gathering): keep running."""

    def __init__(self, name: str = "Idle") -> None:
        super().__init__(name)

    def poll(self) -> Status:
        """Wait."""
        return Status.RUNNING
