"""Execution failures are retried another way before a pair is given up; construction ones not.

Ticked whole over a scripted robot (:mod:`run_doubles`): the join or the use of the first plan
fails as scripted, call by call, and the tree's repair either starts the same plan again (an
execution failure with retries left) or records the attempt and plans the next pair.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import py_trees
import pytest
from run_doubles import (
    FOAM_JOIN,
    HIT_USE,
    RecordingTrace,
    ScriptedRobot,
    blackboard,
    blob,
    failed,
    hit_scenario,
    ok,
    run_hit,
    scripted_components,
    scripted_services,
    world_segmenter,
)
from test_run_replanning import DOMAIN as KITCHEN
from test_run_replanning import PROBLEM as EGGS

from toolsmith.executive import blackboard_keys as keys
from toolsmith.executive.behaviours import perceive
from toolsmith.executive.behaviours.base import ExecutiveSettings
from toolsmith.executive.behaviours.guards import IsTaskDone
from toolsmith.executive.behaviours.neighbourhood import (
    AREA_MARGIN_M,
    MIN_AREA_M,
    intruders,
    prop_areas,
)
from toolsmith.executive.behaviours.records import ActionFailure, CurrentPlan
from toolsmith.executive.behaviours.recovery import (
    COMFORT_XY_M,
    SPOT_CLEARANCE_M,
    SPOT_MIN_RADIUS_M,
    SPOT_REACH_M,
    collision_point,
    free_spot,
    obstruction,
)
from toolsmith.executive.behaviours.repair import _from_the_join
from toolsmith.executive.failures import classify
from toolsmith.executive.plan_mapping import PlanStep, replays
from toolsmith.executive.runner import RunResult
from toolsmith.executive.trees.run_tree import PLAN_SLOT
from toolsmith.perception.prop_readings import PropReading
from toolsmith.perception.scene_object import SceneObject
from toolsmith.perception.segmentation import DeclaredObject, ObjectCluster
from toolsmith.planner.construction import Construction, Outcome
from toolsmith.planner.grounding import ground
from toolsmith.planner.pddl.parsing import parse_domain, parse_problem
from toolsmith.worlds.layout import WORKSPACE_RADIUS_M, table_top_bounds_m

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


def test_every_skill_is_aimed_at_the_props_as_the_latest_look_read_them(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    looks: list[int] = []

    def read(services: object, frame: object, before: object = None) -> dict[str, PropReading]:
        looks.append(len(looks))  # the n-th look reads the nail n mm lower
        head = np.array([0.5, 0.0, 0.65 - 0.001 * looks[-1]])
        return {"nail": PropReading("nail", head, None, 40)}

    monkeypatch.setattr(perceive, "read_prop_parts", read)
    robot = ScriptedRobot(outcomes={FOAM_JOIN: [(30, failed(NO_REACH)), (48, ok())]})
    result, _ = _run(robot)
    assert result.success and len(looks) >= 2
    heights = [round(float(b["nail"].target_m[2]), 4) for b in robot.believed_props if b]
    assert heights and heights[-1] == round(0.65 - 0.001 * looks[-1], 4)  # the last look's
    assert heights[0] == 0.65 and len(set(heights)) > 1  # the first look's, then later ones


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
        (Outcome.USE_FAILED, "sliding under the egg: pancake_normal_z 1 (needs < -0.5)",
         "use_short", "construction"),
        (Outcome.ATTACH_FAILED, "the tip missed red_block (12 mm beside it)", "grasp",
         "execution"),
        (Outcome.ATTACH_FAILED, "the jaws missed coin (5 mm beside it)", "grasp", "execution"),
        (Outcome.ATTACH_FAILED, "coin is not perceived (not in the latest camera frame)",
         "grasp", "execution"),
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


def test_an_object_in_the_way_is_moved_to_a_free_spot_before_the_retry() -> None:
    blocked = "cannot descend onto screwdriver_small: line collides near (0.500, 0.405, 0.606) m"
    robot = ScriptedRobot(outcomes={FOAM_JOIN: [(30, failed(blocked)), (48, ok())]})
    result, trace = _run(robot)
    assert result.success and result.failed_attempts == 0
    moves = [entry for entry in robot.log if entry.startswith("relocate")]
    assert len(moves) == 1 and moves[0].startswith("relocate wood_long_endPoint")
    (recovery,) = trace.of("recovery")
    assert recovery["moved"] == "wood_long_endPoint" and recovery["move_success"] is True
    assert recovery["retried"] is True
    x, y = recovery["spot"]
    assert math.dist((x, y), (0.5, 0.405)) >= SPOT_CLEARANCE_M
    # released, looked again, moved it, looked again, then the join's second try
    first_join = robot.log.index(FOAM_JOIN)
    after = robot.log[first_join + 1 :]
    assert after[:6] == [
        "release", "capture", moves[0], "capture", "moved_to wood_long_endPoint", FOAM_JOIN
    ]  # fmt: skip


def test_a_collision_with_nothing_perceived_near_it_only_retries() -> None:
    blocked = "sliding the jaws: arm collides at (0.800, -0.500, 0.900) m"
    robot = ScriptedRobot(outcomes={FOAM_JOIN: [(30, failed(blocked)), (48, ok())]})
    result, trace = _run(robot)
    assert result.success and not any(e.startswith("relocate") for e in robot.log)
    (recovery,) = trace.of("recovery")
    assert recovery["moved"] is None and recovery["why"] == "no perceived object near that point"


def test_a_handle_the_join_cannot_reach_is_moved_nearer_the_arm() -> None:
    far = (
        "cannot reach screwdriver_small: no collision-free IK solution for (0.560, 0.070, 0.700) m"
    )
    robot = ScriptedRobot(outcomes={FOAM_JOIN: [(30, failed(far)), (48, ok())]})
    result, trace = _run(robot)
    assert result.success and result.failed_attempts == 0
    (recovery,) = trace.of("recovery")
    assert recovery["moved"] == "screwdriver_small"
    assert recovery["why"].startswith("screwdriver_small is out of reach: moved to")
    assert math.dist(recovery["spot"], COMFORT_XY_M) < math.dist((0.56, 0.07), COMFORT_XY_M)


def test_a_use_that_cannot_reach_moves_nothing() -> None:
    pose = "raising the head over the nail: hand pose unreachable at (0.506, 0.563, 1.004) m"
    robot = ScriptedRobot(outcomes={USE: [(30, failed(pose)), (48, ok())]})
    result, trace = _run(robot)
    assert result.success and not any(e.startswith("relocate") for e in robot.log)
    (recovery,) = trace.of("recovery")
    assert recovery["moved"] is None


def test_collision_points_are_read_from_both_wordings() -> None:
    at = collision_point("bringing the magnet: arm collides at (0.379, -0.423, 0.608) m")
    near = collision_point("cannot descend onto x: line collides near (0.5, 0.1, 0.6) m")
    assert at is not None and np.allclose(at, [0.379, -0.423, 0.608])
    assert near is not None and np.allclose(near, [0.5, 0.1, 0.6])
    ik = collision_point("cannot reach x: no collision-free IK solution for (0.7, -0.1, 0.9) m")
    pose = collision_point("turning: hand pose unreachable at (0.495, 0.331, 0.865) m")
    assert ik is not None and np.allclose(ik, [0.7, -0.1, 0.9])
    assert pose is not None and np.allclose(pose, [0.495, 0.331, 0.865])
    assert collision_point("no grip on bowl: fingers feel 0.0 N / 0.0 N") is None


def test_the_obstruction_is_the_nearest_object_not_in_the_construction() -> None:
    places = {"a": (0.40, 0.0, 0.62), "b": (0.45, 0.0, 0.62), "c": (0.6, 0.3, 0.62)}
    scene = {name: SceneObject.from_points(name, blob(xyz)) for name, xyz in places.items()}
    point = np.array([0.41, 0.0, 0.62])
    assert obstruction(point, scene, keep=()) == "a"
    assert obstruction(point, scene, keep=("a",)) == "b"
    assert obstruction(point, scene, keep=("a", "b")) is None  # c is 36 cm away


def test_a_free_spot_is_in_reach_and_clear_of_everything_seen() -> None:
    assert pytest.approx(WORKSPACE_RADIUS_M - 0.12) == SPOT_REACH_M
    rng = np.random.default_rng(0)
    occupied = np.column_stack([rng.uniform(0.3, 0.7, 400), rng.uniform(-0.5, 0.1, 400),
                                np.full(400, 0.62)])  # fmt: skip
    spot = free_spot(occupied, [np.array([0.5, 0.3, 0.7])])
    assert spot is not None
    near = free_spot(occupied, near=(0.45, 0.0))
    assert near is not None and math.dist(near, (0.45, 0.0)) < math.dist(spot, (0.45, 0.0))
    assert np.linalg.norm(occupied[:, :2] - np.asarray(near), axis=1).min() >= SPOT_CLEARANCE_M
    assert SPOT_MIN_RADIUS_M <= math.hypot(*spot) <= SPOT_REACH_M
    gaps = np.linalg.norm(occupied[:, :2] - np.asarray(spot), axis=1)
    assert gaps.min() >= SPOT_CLEARANCE_M and math.dist(spot, (0.5, 0.3)) >= SPOT_CLEARANCE_M
    x_min, x_max, y_min, y_max = table_top_bounds_m()
    grid = np.array([(x, y, 0.62) for x in np.arange(x_min, x_max, 0.02)
                     for y in np.arange(y_min, y_max, 0.02)])  # fmt: skip
    assert free_spot(grid) is None  # the table is full


def test_a_retry_runs_the_plan_from_its_join_the_steps_before_it_being_done(
    tmp_path: Path,
) -> None:
    (tmp_path / "d.pddl").write_text(KITCHEN)
    (tmp_path / "p.pddl").write_text(EGGS)  # crack, join-flip, flip
    domain = parse_domain(tmp_path / "d.pddl")
    task = ground(domain, parse_problem(tmp_path / "p.pddl", domain))
    index = {(op.name, *op.args): i for i, op in enumerate(task.operators)}
    crack, join, flip = (index[n] for n in (("crack", "egg"), ("join-flip", "obj0", "obj1"),
                                            ("flip", "egg")))  # fmt: skip
    steps = (
        PlanStep(crack, "symbolic", "(crack egg)"),
        PlanStep(join, "join", "(join-flip obj0 obj1)", "flip", "obj0", "obj1"),
        PlanStep(flip, "use", "(flip egg)", "flip"),
    )
    plan = CurrentPlan(1, steps, join, Construction("flip", "obj0", "obj1", True, 1.0))
    cracked = task.operators[crack].apply(task.initial_state)
    assert not replays(task, cracked, tuple(s.index for s in steps))  # crack cannot run again
    assert _from_the_join(plan, task, cracked) == steps[1:]
    assert _from_the_join(plan, task, task.initial_state) is None  # the egg is not cracked


class _Mover(ScriptedRobot):
    """A scripted robot whose moves really move the object in the segmenter's world.

    An object in ``stays`` is not moved although the skill says it was.
    """

    places: dict[str, tuple[float, float, float]]
    stays: frozenset[str] = frozenset()

    def relocate(self, name: str, xy_m: tuple[float, float]) -> Any:
        skill = super().relocate(name, xy_m)
        if name not in self.relocate_fails and name not in self.stays:
            self.places[name] = (xy_m[0], xy_m[1], 0.62)
        return skill


BLOCKED = "cannot descend onto screwdriver_small: line collides near (0.500, 0.405, 0.606) m"


def _mover(fails: set[str] | None = None) -> tuple[_Mover, dict[str, tuple[float, float, float]]]:
    places = {o.name: (o.pose.position[0], o.pose.position[1], 0.62) for o in SCENARIO.objects}
    robot = _Mover(outcomes={FOAM_JOIN: [(30, failed(BLOCKED)), (48, ok())]},
                   relocate_fails=fails or set())  # fmt: skip
    robot.places = places
    return robot, places


def test_the_moved_object_is_found_again_at_its_new_spot() -> None:
    robot, places = _mover()
    sizes = dict.fromkeys(places, 0.03)
    _, trace = run_hit(robot, segmenter=world_segmenter(places, sizes))
    (recovery,) = trace.of("recovery")
    assert recovery["moved"] == "wood_long_endPoint"
    agains = [e for e in trace.of("perception") if e["stage"] == "again"]
    assert agains[1]["unmatched_objects"] == []  # bound at the spot it was put
    stick = blackboard().get(keys.SCENE)["wood_long_endPoint"]
    assert math.dist(stick.centroid[:2], recovery["spot"]) < 0.01
    assert recovery["arrived"] is True and "moved_to wood_long_endPoint" in robot.log


def test_a_move_the_camera_does_not_see_arrive_tells_the_robot_nothing() -> None:
    robot, places = _mover()
    robot.stays = frozenset({"wood_long_endPoint"})
    before = places["wood_long_endPoint"]
    _, trace = run_hit(robot, segmenter=world_segmenter(places, dict.fromkeys(places, 0.03)))
    (recovery,) = trace.of("recovery")
    assert recovery["move_success"] is True and recovery["arrived"] is False
    assert not any(e.startswith("moved_to") for e in robot.log)
    stick = blackboard().get(keys.SCENE)["wood_long_endPoint"]
    assert stick.in_view and math.dist(stick.centroid[:2], before[:2]) < 0.01  # where it was


def test_a_move_that_fails_is_released_and_the_plan_still_retried() -> None:
    robot, places = _mover(fails={"wood_long_endPoint"})
    _, trace = run_hit(robot, segmenter=world_segmenter(places, dict.fromkeys(places, 0.03)))
    (recovery,) = trace.of("recovery")
    assert recovery["move_success"] is False and recovery["retried"] is True
    move = next(i for i, e in enumerate(robot.log) if e.startswith("relocate"))
    assert robot.log[move + 1 : move + 3] == ["release", "capture"]
    assert not any(e.startswith("moved_to") for e in robot.log)


def test_a_run_that_ends_during_a_recovery_keeps_the_attempt() -> None:
    steps = (PlanStep(2, "join", FOAM_JOIN, "hit", "yellow_foam", "screwdriver_small"),)
    built = Construction("hit", "yellow_foam", "screwdriver_small", True, 1.0)
    failure = ActionFailure(1, FOAM_JOIN, Outcome.ATTACH_FAILED, BLOCKED, "execution", True)
    services = scripted_services(SCENARIO, ScriptedRobot(), scripted_components({}, {}))
    for pending_in_failure in (True, False):
        keys.reset_blackboard(services.grounded.task.initial_state)
        bb = py_trees.blackboard.Client(name="setup")
        for key in (keys.PLAN, keys.FAILURE):
            bb.register_key(key=key, access=keys.WRITE)
        plan = CurrentPlan(1, steps, 2, built, retry=1)
        if pending_in_failure:  # the repair had not finished
            bb.set(keys.FAILURE, failure)
        else:  # the retried plan was running
            plan = dataclasses.replace(plan, pending=failure)
        bb.set(keys.PLAN, plan)
        done = IsTaskDone()
        done.setup(services=services)
        done.tick_once()
        assert done.status == py_trees.common.Status.FAILURE
        (attempt,) = blackboard().get(keys.ATTEMPTS)
        assert (attempt.outcome, attempt.kind, attempt.recoveries) == (
            Outcome.ATTACH_FAILED, "execution", 1
        )  # fmt: skip
        done.tick_once()
        assert len(blackboard().get(keys.ATTEMPTS)) == 1  # recorded once


NAIL = next(p for p in SCENARIO.props if p.kind == "nail").pose.position


class _Spiller(_Mover):
    """A scripted robot whose first repair's release knocks the metal square onto the nail.

    The square lies 10 cm from the nail at first (outside its area) and lands 4 cm from it, 6 cm
    from where it was seen: within the binding's gate, so the next frame still names it.
    """

    def release(self) -> Any:
        skill = super().release()
        if self.log.count("release") == 2:  # the first repair's (the first is after the scans)
            self.places["metal_square"] = (NAIL[0], NAIL[1] + 0.04, 0.62)
        return skill


def test_a_use_short_beside_an_object_on_the_prop_clears_the_prop_and_tries_again() -> None:
    places = {o.name: (o.pose.position[0], o.pose.position[1], 0.62) for o in SCENARIO.objects}
    places["metal_square"] = (NAIL[0], NAIL[1] + 0.10, 0.62)
    robot = _Spiller(outcomes={USE: [(30, failed(SHORT)), (48, ok())]})
    robot.places = places
    told = [DeclaredObject(name, xyz) for name, xyz in places.items()]
    view = world_segmenter(places, dict.fromkeys(places, 0.03))
    _, trace = run_hit(robot, segmenter=view, declared=told)
    (seen,) = trace.of("neighbourhood")
    assert seen["objects"] == [{"object": "metal_square", "prop": "nail"}]
    (recovery,) = trace.of("recovery")
    assert recovery["kind"] == "execution" and recovery["moved"] == "metal_square"
    assert recovery["why"].startswith("metal_square lies in the nail's area")
    assert recovery["reason"].startswith(SHORT)
    assert any(e.startswith("relocate metal_square") for e in robot.log)
    assert _join_variants(robot, FOAM_JOIN) == [0, 1]


def test_a_use_short_with_the_prop_clear_is_the_pairs() -> None:
    places = {o.name: (o.pose.position[0], o.pose.position[1], 0.62) for o in SCENARIO.objects}
    robot = _Mover(outcomes={USE: [(30, failed(SHORT)), (48, ok())]})
    robot.places = places
    result, trace = run_hit(robot, segmenter=world_segmenter(places, dict.fromkeys(places, 0.03)))
    assert trace.of("neighbourhood") == [] and trace.of("recovery") == []
    first = result.result(SCENARIO.name, SCENARIO.seed, None).attempts[0]
    assert first.kind == "construction" and first.reason == SHORT


def test_prop_areas_reach_as_far_as_the_unnamed_points_near_the_told_place() -> None:
    near = ObjectCluster(0, np.array([[0.5, -0.3, 0.62], [0.58, -0.3, 0.62]]))
    far = ObjectCluster(1, np.array([[0.9, 0.4, 0.62]]))
    lying = SceneObject.from_points("coin", blob((0.52, -0.3, 0.62)))
    (area,) = prop_areas([("nail", 0.5, -0.3)], [near, far], {"coin": lying})
    assert area.radius_m == pytest.approx(0.08 + AREA_MARGIN_M)
    assert area.already == ("coin",)  # there from the start: the scene put it there
    assert intruders([area], {"coin": lying}, ()) == []
    moved = SceneObject.from_points("stick", blob((0.55, -0.31, 0.62)))
    assert intruders([area], {"stick": moved}, ()) == [("stick", "nail")]
    assert intruders([area], {"stick": moved}, ("stick",)) == []
    (bare,) = prop_areas([("pan", 0.2, 0.2)], [far], {})
    assert bare.radius_m == pytest.approx(MIN_AREA_M + AREA_MARGIN_M)


def test_with_moves_off_a_recovery_only_takes_the_handle_another_way() -> None:
    robot = ScriptedRobot(outcomes={FOAM_JOIN: [(30, failed(BLOCKED)), (48, ok())]})
    result, trace = _run(robot, ExecutiveSettings(recovery_moves=False))
    assert result.success and not any(e.startswith("relocate") for e in robot.log)
    (recovery,) = trace.of("recovery")
    assert recovery["moved"] is None and recovery["why"] == "recovery moves are off"
    assert _join_variants(robot, FOAM_JOIN) == [0, 1]
