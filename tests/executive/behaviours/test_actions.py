"""The plan subtree tick by tick: the gate, physical steps, the monitor, timeouts and cancels."""

from __future__ import annotations

import py_trees
import pytest
from run_doubles import (
    RecordingTrace,
    ScriptedRobot,
    blackboard,
    failed,
    ok,
    scripted_components,
    scripted_services,
    small_scenario,
)

from toolsmith.executive import blackboard_keys as keys
from toolsmith.executive.behaviours.base import ExecutiveSettings, Services
from toolsmith.executive.behaviours.records import CurrentPlan
from toolsmith.executive.plan_mapping import construction_index, map_step
from toolsmith.executive.trees.plan_tree import create_plan_tree
from toolsmith.planner.construction import Construction

Status = py_trees.common.Status
SCENARIO = small_scenario("woodworking-hit-nail", ["metal_square", "wood_long_endPoint"])
JOIN = "(join-hit metal_square wood_long_endPoint)"
USE = "(hit nail1 wood-block)"


def _plan_tree(
    robot: ScriptedRobot, settings: ExecutiveSettings | None = None
) -> tuple[py_trees.behaviour.Behaviour, Services, RecordingTrace]:
    trace = RecordingTrace()
    services = scripted_services(
        SCENARIO, robot, scripted_components({}, {}), settings=settings, trace=trace
    )
    grounded = services.grounded
    task = grounded.task
    keys.reset_blackboard(task.initial_state)
    join = construction_index(task, "hit", "obj0", "obj1")
    use = next(i for i, op in enumerate(task.operators) if op.name == "hit")
    assert join is not None
    steps = tuple(map_step(task, i, grounded.binding, "hit") for i in (join, use))
    built = Construction("hit", steps[0].action_part, steps[0].handle, True, 1.5)
    plan = CurrentPlan(1, steps, join, built)
    blackboard().set(keys.PLAN, plan)
    tree = create_plan_tree(plan)
    for node in tree.iterate():
        node.setup(services=services)
    return tree, services, trace


def _statuses(tree: py_trees.behaviour.Behaviour) -> list[Status]:
    return [child.status for child in tree.children]


def test_a_plan_runs_its_steps_in_order_and_reaches_the_goal() -> None:
    robot = ScriptedRobot(outcomes={JOIN: (48, ok("joined")), USE: (30, ok("nail in"))})
    tree, services, trace = _plan_tree(robot)
    R, S, N = Status.RUNNING, Status.SUCCESS, Status.INVALID
    expected = [
        (R, [S, R, N]),  # 24 of the join's 48 steps
        (R, [S, S, R]),  # the join ends; the use starts and runs 24 of 30
        (S, [S, S, S]),
    ]
    for status, children in expected:
        tree.tick_once()
        assert (tree.status, _statuses(tree)) == (status, children)
    bb = blackboard()
    assert services.grounded.task.is_goal(bb.get(keys.STATE))
    (attempt,) = bb.get(keys.ATTEMPTS)
    assert (attempt.outcome, *attempt.construction.pair) == (
        "success",
        "metal_square",
        "wood_long_endPoint",
    )
    assert trace.of("attempt")[0]["outcome"] == "success"
    assert [e["skill"] for e in trace.of("trajectory")] == ["join", "use"]
    assert services.clock.sim_s == pytest.approx((48 + 30) / 240)


def test_a_failed_join_marks_the_plan_failed_and_the_gate_keeps_it_from_running_again() -> None:
    robot = ScriptedRobot(outcomes={JOIN: (24, failed("magnets 20 mm apart"))})
    tree, _, trace = _plan_tree(robot)
    tree.tick_once()
    assert tree.status == Status.FAILURE
    assert _statuses(tree)[:2] == [Status.SUCCESS, Status.FAILURE]
    bb = blackboard()
    failure = bb.get(keys.FAILURE)
    assert (failure.outcome, failure.reason) == ("attach_failed", "magnets 20 mm apart")
    assert trace.of("attempt")[0]["outcome"] == "attach_failed"
    tree.tick_once()  # ticked again by the selector: the gate answers no
    assert _statuses(tree)[:2] == [Status.FAILURE, Status.INVALID]
    assert robot.log.count(JOIN) == 1


def test_the_monitor_flags_a_join_the_world_does_not_report() -> None:
    robot = ScriptedRobot(outcomes={JOIN: (24, ok("joined"))}, silent={JOIN})
    tree, _, _ = _plan_tree(robot)
    tree.tick_once()
    assert tree.status == Status.FAILURE
    failure = blackboard().get(keys.FAILURE)
    assert failure.outcome == "attach_failed"
    assert "the world does not report (has-hammer)" in failure.reason


def test_a_use_whose_tool_came_apart_is_a_construction_failure() -> None:
    robot = ScriptedRobot(
        outcomes={JOIN: (24, ok()), USE: (24, failed("came apart"))}, came_apart_on_use={USE}
    )
    tree, services, _ = _plan_tree(robot)
    tree.tick_once()
    tree.tick_once()
    assert tree.status == Status.FAILURE
    assert blackboard().get(keys.FAILURE).outcome == "attach_failed"
    robot = ScriptedRobot(outcomes={JOIN: (24, ok()), USE: (24, failed("nail 1 mm deep"))})
    tree, services, _ = _plan_tree(robot)
    tree.tick_once()
    tree.tick_once()
    failure = blackboard().get(keys.FAILURE)
    assert (failure.outcome, failure.reason) == ("use_failed", "nail 1 mm deep")
    # The world reports the tool still in the hand: the believed state keeps (has-hammer).
    task = services.grounded.task
    assert task.fact_index["(has-hammer)"] in {
        f for f in range(len(task.facts)) if blackboard().get(keys.STATE) >> f & 1
    }


def test_a_skill_past_the_action_timeout_is_cancelled_and_fails() -> None:
    robot = ScriptedRobot(outcomes={JOIN: (10_000, ok())})
    settings = ExecutiveSettings(action_timeout_s=0.25)  # 60 physics steps
    tree, _, _ = _plan_tree(robot, settings)
    statuses = []
    for _ in range(4):
        tree.tick_once()
        statuses.append(tree.status)
    # 24, 48, 72 steps: cancelled at 72 (past 60), then 10 steps of braking.
    assert statuses == [Status.RUNNING, Status.RUNNING, Status.RUNNING, Status.FAILURE]
    assert robot.skills[0].cancelled
    reason = blackboard().get(keys.FAILURE).reason
    assert reason.startswith("timed out after 0.25 s: cancelled")


def test_interrupting_a_running_step_brakes_the_skill_to_rest() -> None:
    robot = ScriptedRobot(outcomes={JOIN: (10_000, ok())})
    tree, _, _ = _plan_tree(robot)
    tree.tick_once()
    assert tree.status == Status.RUNNING
    tree.stop(Status.INVALID)  # what the selector does when a guard fires
    skill = robot.skills[0]
    assert skill.cancelled and skill.result is not None and skill.result.cancelled
    assert _statuses(tree) == [Status.INVALID] * 3
    assert blackboard().get(keys.FAILURE) is None  # an interruption is no failed attempt
