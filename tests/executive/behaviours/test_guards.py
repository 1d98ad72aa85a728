"""The guards, tick by tick: FAILURE while their condition does not hold, else SUCCESS."""

from __future__ import annotations

import py_trees
import pytest
from run_doubles import (
    ScriptedRobot,
    blackboard,
    scripted_components,
    scripted_services,
    small_scenario,
)

from toolsmith.executive import blackboard_keys as keys
from toolsmith.executive.behaviours.base import ExecutiveSettings, Services
from toolsmith.executive.behaviours.guards import (
    Idle,
    IsAbortRequested,
    IsBudgetSpent,
    IsExhausted,
    IsGoalReached,
    IsRunTimedOut,
    IsTaskDone,
)
from toolsmith.executive.behaviours.records import ActionFailure, AttemptRecord
from toolsmith.executive.operator import ScriptedOperator
from toolsmith.planner.construction import Construction, Outcome

Status = py_trees.common.Status
SCENARIO = small_scenario("woodworking-hit-nail", ["metal_square", "wood_long_endPoint"])


def _services(**kwargs: object) -> Services:
    services = scripted_services(SCENARIO, ScriptedRobot(), scripted_components({}, {}), **kwargs)
    keys.reset_blackboard(services.grounded.task.initial_state)
    return services


def _ready(behaviour: py_trees.behaviour.Behaviour, services: Services) -> None:
    behaviour.setup(services=services)


def _attempt(n: int, outcome: str) -> AttemptRecord:
    return AttemptRecord(n, Construction("hit", "a", "b", True, 1.0), Outcome(outcome), "scripted")


def test_abort_fires_when_the_operator_asks_and_writes_the_outcome() -> None:
    services = _services(operator=ScriptedOperator.from_text("abort-after 2"))
    guard = IsAbortRequested()
    _ready(guard, services)
    for expected in (Status.FAILURE, Status.FAILURE, Status.SUCCESS):
        guard.tick_once()
        assert guard.status == expected
    outcome = blackboard().get(keys.OUTCOME)
    assert outcome.kind == "aborted" and "operator" in outcome.reason


def test_abort_fires_on_ctrl_c_and_on_an_abort_decision() -> None:
    services = _services()
    guard = IsAbortRequested()
    _ready(guard, services)
    guard.tick_once()
    assert guard.status == Status.FAILURE
    services.interrupted = True
    guard.tick_once()
    assert guard.status == Status.SUCCESS
    assert "Ctrl-C" in blackboard().get(keys.OUTCOME).reason
    services = _services()
    guard = IsAbortRequested()
    _ready(guard, services)
    blackboard().set(keys.ABORT, True)
    guard.tick_once()
    assert guard.status == Status.SUCCESS


def test_the_budget_counts_failed_attempts_once_the_repair_is_done() -> None:
    services = _services(settings=ExecutiveSettings(budget=2))
    guard, bb = IsBudgetSpent(), blackboard()
    _ready(guard, services)
    bb.set(keys.ATTEMPTS, (_attempt(1, "use_failed"),))
    guard.tick_once()
    assert guard.status == Status.FAILURE
    bb.set(keys.ATTEMPTS, (_attempt(1, "use_failed"), _attempt(2, "vetoed")))
    bb.set(keys.FAILURE, ActionFailure(2, "(join-hit a b)", "attach_failed", "scripted"))
    guard.tick_once()
    assert guard.status == Status.FAILURE  # the repair of attempt 2 is not done
    bb.set(keys.FAILURE, None)
    guard.tick_once()
    assert guard.status == Status.SUCCESS
    assert bb.get(keys.OUTCOME).kind == "budget"


def test_no_budget_never_fires() -> None:
    services = _services()
    guard = IsBudgetSpent()
    _ready(guard, services)
    blackboard().set(keys.ATTEMPTS, tuple(_attempt(n, "attach_failed") for n in range(1, 50)))
    guard.tick_once()
    assert guard.status == Status.FAILURE


def test_the_goal_guard_and_the_verdict_read_the_believed_state() -> None:
    services = _services()
    task = services.grounded.task
    goal, verdict, bb = IsGoalReached(), IsTaskDone(), blackboard()
    for behaviour in (goal, verdict):
        _ready(behaviour, services)
    goal.tick_once()
    verdict.tick_once()
    assert (goal.status, verdict.status) == (Status.FAILURE, Status.FAILURE)
    bb.set(keys.STATE, task.initial_state | task.goal_mask)
    goal.tick_once()
    verdict.tick_once()
    assert (goal.status, verdict.status) == (Status.SUCCESS, Status.SUCCESS)
    assert bb.get(keys.OUTCOME).kind == "success"


def test_the_verdict_gives_the_reason_the_run_stopped() -> None:
    services = _services()
    exhausted, verdict, bb = IsExhausted(), IsTaskDone(), blackboard()
    for behaviour in (exhausted, verdict):
        _ready(behaviour, services)
    exhausted.tick_once()
    assert exhausted.status == Status.FAILURE
    bb.set(keys.EXHAUSTED, True)
    exhausted.tick_once()
    verdict.tick_once()
    assert (exhausted.status, verdict.status) == (Status.SUCCESS, Status.FAILURE)
    assert verdict.feedback_message == "no construction is left to try"


def test_the_run_timeout_reads_the_wall_clock() -> None:
    services = _services(settings=ExecutiveSettings(run_timeout_s=0.05))
    guard = IsRunTimedOut()
    _ready(guard, services)
    guard.tick_once()
    assert guard.status == Status.FAILURE
    import time

    time.sleep(0.06)
    guard.tick_once()
    assert guard.status == Status.SUCCESS
    assert blackboard().get(keys.OUTCOME).kind == "timeout"


def test_a_guarded_selector_idles_until_a_guard_fires() -> None:
    services = _services(operator=ScriptedOperator.from_text("abort-after 3"))
    guard, idle = IsAbortRequested(), Idle()
    selector = py_trees.composites.Selector("tasks", memory=False, children=[guard, idle])
    for node in selector.iterate():
        node.setup(services=services)
    expected = [Status.RUNNING, Status.RUNNING, Status.RUNNING, Status.SUCCESS]
    for status in expected:
        selector.tick_once()
        assert selector.status == status
    assert idle.status == Status.INVALID  # interrupted when the guard fired


def test_setup_without_services_is_refused() -> None:
    guard = IsGoalReached()
    with pytest.raises(KeyError, match="setup needs services"):
        guard.setup()
    with pytest.raises(RuntimeError, match=r"setup\(services=\.\.\.\) was not called"):
        guard.tick_once()
