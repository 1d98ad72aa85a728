"""Plan or repair, tick by tick: first plan, operator decisions, escalation, repair."""

from __future__ import annotations

import py_trees
from run_doubles import (
    RecordingTrace,
    ScriptedRobot,
    blackboard,
    prediction,
    scripted_components,
    scripted_services,
    small_scenario,
)

from toolsmith.executive import blackboard_keys as keys
from toolsmith.executive.behaviours.base import Services
from toolsmith.executive.behaviours.planning import PlanOrRepair
from toolsmith.executive.behaviours.records import ActionFailure, CurrentPlan
from toolsmith.executive.live_scores import LiveScoreSource, ObjectEvidence
from toolsmith.executive.operator import Operator, ScriptedOperator
from toolsmith.perception.io.score_tables import SHAPE_OUTPUTS
from toolsmith.planner.construction import Outcome

Status = py_trees.common.Status
OBJECTS = ["metal_square", "wood_long_endPoint", "screwdriver_small"]
SCENARIO = small_scenario("woodworking-hit-nail", OBJECTS)
MAGNETS = {"metal_square": 1, "wood_long_endPoint": 1, "screwdriver_small": 0}


def _scores() -> LiveScoreSource:
    shape = {
        "metal_square": {"hit": 0.9, "handle": 0.1},
        "wood_long_endPoint": {"hit": 0.2, "handle": 0.8},
        "screwdriver_small": {"hit": 0.1, "handle": 0.7},
    }
    material = {
        "metal_square": "metal",
        "wood_long_endPoint": "wood",
        "screwdriver_small": "plastic",
    }
    return LiveScoreSource(
        {
            name: ObjectEvidence(
                name,
                {k: shape[name].get(k, 0.05) for k in SHAPE_OUTPUTS},
                prediction(material[name]),
                magnets=MAGNETS[name],
            )
            for name in OBJECTS
        }
    )


def _planning(
    operator: Operator | None = None, robot: ScriptedRobot | None = None
) -> tuple[PlanOrRepair, Services, RecordingTrace]:
    trace = RecordingTrace()
    services = scripted_services(
        SCENARIO,
        robot or ScriptedRobot(),
        scripted_components({}, {}),
        operator=operator,
        trace=trace,
        magnets=MAGNETS,
    )
    keys.reset_blackboard(services.grounded.task.initial_state)
    blackboard().set(keys.SCORES, _scores())
    behaviour = PlanOrRepair()
    behaviour.setup(services=services)
    return behaviour, services, trace


def _pair(plan: CurrentPlan | None) -> tuple[str, str] | None:
    join = plan.construction if plan is not None else None
    return (join.action_part, join.handle) if join is not None else None


def test_the_first_plan_builds_the_best_trusted_pair_and_waits_for_its_subtree() -> None:
    behaviour, _, trace = _planning()
    behaviour.tick_once()
    assert behaviour.status == Status.RUNNING
    plan = blackboard().get(keys.PLAN)
    assert plan.n == 1 and plan.construction.trust
    assert _pair(plan) == ("metal_square", "wood_long_endPoint")
    assert [s.label for s in plan.steps] == [
        "(join-hit metal_square wood_long_endPoint)",
        "(hit nail1 wood-block)",
    ]
    (candidates,) = trace.of("scores")
    assert candidates["rejected"] == 4 and candidates["candidates"] == 6
    assert trace.of("plan")[0]["actions"] == [s.label for s in plan.steps]
    assert blackboard().get(keys.EXPANDED) == trace.of("plan")[0]["expanded"]


def test_without_scores_it_fails_so_the_selector_idles() -> None:
    behaviour, _, _ = _planning()
    blackboard().set(keys.SCORES, None)
    behaviour.tick_once()
    assert behaviour.status == Status.FAILURE
    assert behaviour.feedback_message == "waiting for the scores"


def test_a_veto_records_the_pair_and_the_next_tick_plans_another() -> None:
    behaviour, _, trace = _planning(ScriptedOperator.from_text("veto\napprove"))
    behaviour.tick_once()
    bb = blackboard()
    assert behaviour.status == Status.RUNNING and bb.get(keys.PLAN) is None
    (vetoed,) = bb.get(keys.ATTEMPTS)
    assert (vetoed.n, vetoed.outcome, vetoed.construction.action_part) == (
        1,
        "vetoed",
        "metal_square",
    )
    assert trace.of("attempt")[0]["outcome"] == "vetoed"
    behaviour.tick_once()
    plan = bb.get(keys.PLAN)
    assert plan.n == 2 and _pair(plan) == ("wood_long_endPoint", "metal_square")


def test_a_legal_edit_builds_the_operators_pair() -> None:
    behaviour, _, trace = _planning(
        ScriptedOperator.from_text("edit wood_long_endPoint metal_square")
    )
    behaviour.tick_once()
    plan = blackboard().get(keys.PLAN)
    assert _pair(plan) == ("wood_long_endPoint", "metal_square")
    assert plan.steps[-1].label == "(hit nail1 wood-block)"
    assert [p["status"] for p in trace.of("plan")] == ["solved", "edited"]
    assert blackboard().get(keys.ATTEMPTS) == ()


def test_an_illegal_edit_is_a_veto_with_the_reason() -> None:
    script = "edit spoon metal_square\nedit metal_square metal_square\napprove"
    behaviour, _, _ = _planning(ScriptedOperator.from_text(script))
    behaviour.tick_once()
    behaviour.tick_once()
    first, second = blackboard().get(keys.ATTEMPTS)
    assert first.outcome == second.outcome == "vetoed"
    assert "'spoon' is not on the table" in first.reason
    assert "both 'metal_square'" in second.reason
    behaviour.tick_once()
    assert blackboard().get(keys.PLAN).n == 3


def test_an_edit_to_a_pair_that_failed_is_refused() -> None:
    script = "veto\nedit metal_square wood_long_endPoint"
    behaviour, _, _ = _planning(ScriptedOperator.from_text(script))
    behaviour.tick_once()
    behaviour.tick_once()
    attempts = blackboard().get(keys.ATTEMPTS)
    assert [a.outcome for a in attempts] == ["vetoed", "vetoed"]
    assert "has already failed" in attempts[1].reason


def test_an_abort_decision_asks_the_guards_to_stop() -> None:
    behaviour, _, _ = _planning(ScriptedOperator.from_text("abort"))
    behaviour.tick_once()
    assert behaviour.status == Status.RUNNING
    assert blackboard().get(keys.ABORT) is True and blackboard().get(keys.PLAN) is None


def test_vetoing_everything_escalates_then_exhausts() -> None:
    behaviour, _, _ = _planning(ScriptedOperator.from_text("otherwise veto"))
    statuses = []
    for _ in range(8):
        behaviour.tick_once()
        statuses.append(behaviour.status)
    assert statuses == [Status.RUNNING] * 6 + [Status.FAILURE] * 2
    attempts = blackboard().get(keys.ATTEMPTS)
    assert [a.construction.trust for a in attempts] == [True, True, False, False, False, False]
    assert len({a.construction.pair for a in attempts}) == 6
    assert blackboard().get(keys.EXHAUSTED) is True


def test_after_a_failure_it_releases_records_the_pair_and_replans_without_it() -> None:
    robot = ScriptedRobot(held=("metal_square", "wood_long_endPoint"))
    behaviour, services, trace = _planning(robot=robot)
    behaviour.tick_once()
    bb = blackboard()
    plan = bb.get(keys.PLAN)
    task = services.grounded.task
    built = task.operators[plan.op].apply(task.initial_state)
    bb.set(keys.STATE, built)
    bb.set(keys.FAILURE, ActionFailure(1, plan.steps[1].label, "use_failed", "nail not driven"))
    # the release takes 60 physics steps: three ticks of 24 (the camera takes a frame in the
    # third); the fourth binds the frame to the objects last seen, then repairs
    for expected_plan in (plan, plan, plan, None):
        behaviour.tick_once()
        assert behaviour.status == Status.RUNNING
        assert bb.get(keys.PLAN) == expected_plan
    assert robot.log[-2:] == ["release", "capture"]
    (again,) = [e for e in trace.of("perception") if e["stage"] == "again"]
    assert again["unmatched_objects"] == []
    assert set(bb.get(keys.SCENE)) == {d.name for d in services.declared}
    assert robot.held is None and bb.get(keys.FAILURE) is None
    assert bb.get(keys.STATE) == task.initial_state  # the tool is gone from the world
    assert trace.of("repair")[0]["reason"] == "set down; arm home"
    assert behaviour.planner is not None and plan.op in behaviour.planner.failed
    behaviour.tick_once()
    assert _pair(bb.get(keys.PLAN)) == ("wood_long_endPoint", "metal_square")


def test_after_an_execution_failure_it_releases_looks_moves_looks_and_republishes() -> None:
    # The join of plan 1 could not descend because of an object where the hand was going; the
    # repair is ticked one tick at a time.
    robot = ScriptedRobot(held=("metal_square", "wood_long_endPoint"))
    behaviour, services, trace = _planning(robot=robot)
    behaviour.tick_once()
    bb = blackboard()
    plan = bb.get(keys.PLAN)
    assert plan.publication == 1 and plan.retry == 0
    x, y, _ = next(d.position_m for d in services.declared if d.name == "screwdriver_small")
    reason = f"cannot descend onto wood_long_endPoint: line collides near ({x}, {y}, 0.65) m"
    failure = ActionFailure(1, plan.steps[0].label, Outcome.ATTACH_FAILED, reason, "execution",
                            True)  # fmt: skip
    bb.set(keys.FAILURE, failure)
    # release: 60 steps, three ticks (a frame in the third); the decision (the move starts);
    # the relocate: 72 steps, three ticks (a frame in the third); then the restart
    expected_logs = ["release", "release", "capture", "relocate", "relocate", "relocate",
                     "capture", "moved_to"]  # fmt: skip
    for tick, last in enumerate(expected_logs):
        behaviour.tick_once()
        assert behaviour.status == Status.RUNNING, tick
        assert robot.log[-1].startswith(last), (tick, robot.log[-1])
        assert bb.get(keys.PLAN).publication == (2 if last == "moved_to" else 1), tick
    retried = bb.get(keys.PLAN)
    assert retried.retry == 1 and retried.pending == failure and retried.steps == plan.steps
    assert bb.get(keys.FAILURE) is None and bb.get(keys.ATTEMPTS) == ()
    (recovery,) = trace.of("recovery")
    assert recovery["moved"] == "screwdriver_small" and recovery["retried"] is True
    assert behaviour.planner is not None and plan.op not in behaviour.planner.failed
