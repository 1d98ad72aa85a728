"""Execution failures are retried another way before a pair is given up; construction ones not.

Ticked whole over a scripted robot (:mod:`run_doubles`): the join or the use of the first plan
fails as scripted, call by call, and the tree's repair either starts the same plan again (an
execution failure with retries left) or records the attempt and plans the next pair.
"""

from __future__ import annotations

from typing import Any

import pytest
from run_doubles import (
    FOAM_JOIN,
    HIT_USE,
    RecordingTrace,
    ScriptedRobot,
    failed,
    hit_scenario,
    ok,
    run_hit,
)

from toolsmith.executive.behaviours.base import ExecutiveSettings
from toolsmith.executive.failures import classify
from toolsmith.executive.runner import RunResult
from toolsmith.executive.trees.run_tree import PLAN_SLOT
from toolsmith.planner.construction import Outcome

SCENARIO = hit_scenario()
USE = HIT_USE
NO_REACH = "cannot reach screwdriver_small: no collision-free IK solution for (0.7, 0.1, 0.7) m"
SHORT = "nail_depth_mm 1.2 (needs nail_depth_mm >= 5)"


def _run(
    robot: ScriptedRobot, settings: ExecutiveSettings | None = None
) -> tuple[RunResult, RecordingTrace]:
    runner, trace = run_hit(robot, settings)
    return runner.result(SCENARIO.name, SCENARIO.seed, None), trace


def _plan_slot(event: dict[str, Any]) -> str:
    """The name of the subtree in the plan slot of a ``tree`` event's tree."""
    name: str = event["tree"]["children"][1]["children"][0]["children"][PLAN_SLOT]["name"]
    return name


def _join_variants(robot: ScriptedRobot, label: str) -> list[int]:
    return [variant for name, variant in robot.variants if name == label]


def test_a_join_that_cannot_reach_is_retried_with_another_grasp_and_then_works() -> None:
    robot = ScriptedRobot(outcomes={FOAM_JOIN: [(30, failed(NO_REACH)), (48, ok())]})
    result, trace = _run(robot)
    assert result.success and result.failed_attempts == 0
    assert [(*a.construction.pair, a.outcome, a.recoveries) for a in result.attempts] == [
        ("yellow_foam", "screwdriver_small", Outcome.SUCCESS, 1)
    ]
    assert _join_variants(robot, FOAM_JOIN) == [0, 1]
    (recovery,) = trace.of("recovery")
    assert recovery["n"] == 1 and recovery["retry"] == 1 and recovery["kind"] == "execution"
    assert recovery["reason"] == NO_REACH and recovery["retried"] is True
    assert robot.log.count("release") == 2  # home after the scans, the recovery's release
    assert [_plan_slot(t) for t in trace.of("tree")][1:] == ["Plan 1", "Plan 1 (retry 1)"]


def test_a_use_that_fails_by_motion_is_retried_from_the_join() -> None:
    swing = failed("swinging: the swing is infeasible under the joint limits")
    robot = ScriptedRobot(outcomes={USE: [(30, swing), (48, ok())]})
    result, trace = _run(robot)
    assert result.success and result.failed_attempts == 0
    assert _join_variants(robot, FOAM_JOIN) == [0, 1]  # the tool is built again, held anew
    assert [e["step"] for e in trace.of("recovery")] == [USE]


def test_retries_are_bounded_and_the_last_failure_is_the_attempt() -> None:
    robot = ScriptedRobot(outcomes={FOAM_JOIN: (30, failed(NO_REACH))})
    result, trace = _run(robot, ExecutiveSettings(recoveries=2))
    first = result.attempts[0]
    assert first.construction.pair == ("yellow_foam", "screwdriver_small")
    assert (first.outcome, first.kind, first.recoveries) == (Outcome.ATTACH_FAILED, "execution", 2)
    assert _join_variants(robot, FOAM_JOIN) == [0, 1, 2]
    assert [e["retry"] for e in trace.of("recovery")] == [1, 2]
    assert result.success and result.failed_attempts == 1  # the next pair works
    assert result.attempts[1].construction.pair != first.construction.pair


def test_no_recoveries_gives_up_on_the_first_execution_failure() -> None:
    robot = ScriptedRobot(outcomes={FOAM_JOIN: (30, failed(NO_REACH))})
    result, trace = _run(robot, ExecutiveSettings(recoveries=0))
    assert _join_variants(robot, FOAM_JOIN) == [0]
    assert trace.of("recovery") == []
    assert result.attempts[0].kind == "execution" and result.attempts[0].recoveries == 0


@pytest.mark.parametrize(
    ("label", "reason", "kind"),
    [
        (USE, SHORT, "construction"),
        (FOAM_JOIN, "tip does not pierce foam (pressed on yellow_foam with 9.0 N)", "construction"),
        (USE, "came apart: pierce join of yellow_foam loaded with 20 N > 8 N", "construction"),
    ],
)
def test_construction_failures_are_not_retried(label: str, reason: str, kind: str) -> None:
    robot = ScriptedRobot(outcomes={label: (30, failed(reason))})
    result, trace = _run(robot)
    assert trace.of("recovery") == []
    assert _join_variants(robot, FOAM_JOIN) == [0]
    first = result.attempts[0]
    assert first.construction.pair == ("yellow_foam", "screwdriver_small")
    assert first.kind == kind and first.recoveries == 0 and first.reason == reason


@pytest.mark.parametrize(
    ("outcome", "reason", "cause", "kind"),
    [
        (Outcome.ATTACH_FAILED, "no magnet on coin", "precheck", "rule"),
        (Outcome.ATTACH_FAILED, "part does not fit the jaws (thickness 60.0 mm > jaw 30.0 mm)",
         "precheck", "construction"),
        (Outcome.ATTACH_FAILED, NO_REACH, "reach", "execution"),
        (Outcome.ATTACH_FAILED, "cannot descend onto tongs: arm collides at (0.4, 0.2, 0.7) m",
         "reach", "execution"),
        (Outcome.ATTACH_FAILED, "no grip on bowl: fingers feel 0.0 N / 0.1 N", "grasp",
         "execution"),
        (Outcome.ATTACH_FAILED, "magnets 14.0 mm apart (> 10 mm)", "grasp", "construction"),
        (Outcome.ATTACH_FAILED, "coin slid away from the jaws (covered 3 mm)", "grasp",
         "construction"),
        (Outcome.USE_FAILED, "sliding under the egg: hand pose unreachable at (0.8, 0.3, 0.7) m",
         "reach", "execution"),
        (Outcome.USE_FAILED, "no room to swing", "use_short", "execution"),
        (Outcome.USE_FAILED, "timed out after 120 s: carrying the tool", "use_short",
         "execution"),
        (Outcome.USE_FAILED, "came apart: grasp join of coin loaded with 15 N > strength 14 N",
         "grasp", "construction"),
        (Outcome.USE_FAILED, SHORT, "use_short", "construction"),
        (Outcome.VETOED, "vetoed by the operator", "vetoed", "vetoed"),
    ],
)  # fmt: skip
def test_failures_are_classified_by_what_they_say_about_the_pair(
    outcome: Outcome, reason: str, cause: str, kind: str
) -> None:
    failure = classify(outcome, reason)
    assert (failure.cause, failure.kind) == (cause, kind)
    assert failure.execution == (kind == "execution")


def test_a_success_has_no_failure_class() -> None:
    with pytest.raises(ValueError, match="succeeded"):
        classify(Outcome.SUCCESS, "done")


def test_negative_recoveries_are_refused() -> None:
    with pytest.raises(ValueError, match="recoveries must be >= 0, got -1"):
        ExecutiveSettings(recoveries=-1)
