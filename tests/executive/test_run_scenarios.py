"""Whole runs in PyBullet on small tables: replanning, escalation, exhaustion, budget, abort.

Perception's camera and segmentation are real; the scores come from scripted components (by
object name) so that each test fixes which construction ranks first. The physics decides what
works: a foam hammer head does not drive the nail, a screwdriver does not pierce metal or wood,
objects without magnets do not hold.
"""

from __future__ import annotations

from collections.abc import Mapping

import pytest
from run_doubles import (
    HIT_MATERIALS,
    HIT_SHAPE,
    RecordingTrace,
    scripted_components,
    small_scenario,
)

from toolsmith.executive.behaviours.base import ExecutiveSettings
from toolsmith.executive.operator import Operator, ScriptedOperator
from toolsmith.executive.runner import RunResult, run_scenario

FOUR = ["metal_square", "wood_long_endPoint", "screwdriver_small", "yellow_foam"]
WALL_FIELDS = ("t_wall", "seconds", "wall_s", "phases_wall_s")


def _run(
    objects: list[str],
    materials: Mapping[str, tuple[str, float]] = HIT_MATERIALS,
    budget: int | None = None,
    operator: Operator | None = None,
) -> tuple[RunResult, RecordingTrace]:
    trace = RecordingTrace()
    result = run_scenario(
        small_scenario("woodworking-hit-nail", objects),
        scripted_components(HIT_SHAPE, materials),
        ExecutiveSettings(budget=budget),
        operator=operator,
        trace=trace,
        handle_interrupts=False,
    )
    trace.close(result.summary())
    return result, trace


def _pairs(result: RunResult) -> list[tuple[str, str, bool, str]]:
    return [(*a.construction.pair, a.construction.trust, a.outcome) for a in result.attempts]


@pytest.fixture(scope="module")
def replanned() -> tuple[RunResult, RecordingTrace]:
    return _run(FOUR)


def test_the_first_construction_fails_physically_and_the_second_works(replanned) -> None:  # type: ignore[no-untyped-def]
    result, trace = replanned
    assert result.success and result.outcome == "success"
    assert _pairs(result) == [
        ("yellow_foam", "screwdriver_small", True, "use_failed"),
        ("metal_square", "wood_long_endPoint", True, "success"),
    ]
    first, second = result.attempts
    assert first.measured["nail_depth_mm"] < 5 <= second.measured["nail_depth_mm"]
    (repair,) = trace.of("repair")
    assert repair["reason"] == "set yellow_foam down; set screwdriver_small down; arm home"
    assert [p["n"] for p in trace.of("plan")] == [1, 2]
    assert [e["skill"] for e in trace.of("trajectory")][-5:] == [
        "join",
        "use",
        "release",
        "join",
        "use",
    ]
    assert result.sim_s > 0 and result.nodes_expanded == 4


def test_the_same_scenario_and_seed_give_the_same_trace(replanned) -> None:  # type: ignore[no-untyped-def]
    _, first = replanned
    _, second = _run(FOUR)

    def strip(events: list[dict[str, object]]) -> list[dict[str, object]]:
        return [{k: v for k, v in e.items() if k not in WALL_FIELDS} for e in events]

    assert strip(first.events) == strip(second.events)
    assert any(e["event"] == "tick" for e in first.events)


def test_only_a_construction_the_sensors_reject_works_after_escalation() -> None:
    # metal read as ceramic and the stick as plastic: the working pair is rejected while trusted
    materials = {
        **HIT_MATERIALS,
        "metal_square": ("ceramic", 0.05),
        "wood_long_endPoint": ("plastic", 0.05),
    }
    result, trace = _run(FOUR, materials)
    assert result.success
    trusts = [a.construction.trust for a in result.attempts]
    assert trusts[0] and not any(trusts[1:])
    assert _pairs(result)[-1] == ("metal_square", "wood_long_endPoint", False, "success")
    assert [p["trust"] for p in trace.of("plan")] == trusts


def test_when_nothing_works_the_run_ends_with_a_clean_failure_report() -> None:
    result, trace = _run(["yellow_foam", "screwdriver_small", "purple_block"])
    assert not result.success and result.outcome == "exhausted"
    assert result.reason == "no construction is left to try"
    assert len(result.attempts) == 6 == result.failed_attempts
    assert len({a.construction.pair for a in result.attempts}) == 6
    assert all(a.reason for a in result.attempts)
    assert trace.of("plan")[-1]["status"] == "unsolvable"
    assert trace.summary is not None and trace.summary["failed_attempts"] == 6


def test_the_budget_stops_after_the_failed_attempt_is_repaired() -> None:
    result, trace = _run(FOUR, budget=1)
    assert result.outcome == "budget" and not result.success
    assert _pairs(result) == [("yellow_foam", "screwdriver_small", True, "use_failed")]
    assert len(trace.of("repair")) == 1


def test_an_abort_during_the_join_stops_the_arm_smoothly() -> None:
    # the abort comes 60 ticks in: after perception, while the arm carries out the first join
    result, trace = _run(FOUR, operator=ScriptedOperator.from_text("abort-after 60"))
    assert result.outcome == "aborted" and not result.success
    join = [e for e in trace.of("trajectory") if e["skill"] == "join"]
    assert join and join[-1]["cancelled"] is True
    assert result.attempts == ()
    last = trace.of("tick")[-1]["changes"]
    assert last["Toolsmith"] == "FAILURE" and last["Abort requested?"] == "SUCCESS"
