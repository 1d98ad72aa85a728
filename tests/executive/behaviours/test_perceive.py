"""Perceive and Score tick by tick: frame, segmentation, scans with a retry, one object a tick."""

from __future__ import annotations

import math

import numpy as np
import py_trees
import pytest
from run_doubles import (
    RecordingTrace,
    ScriptedRobot,
    blackboard,
    scripted_components,
    scripted_services,
    small_scenario,
    world_segmenter,
)

from toolsmith.executive import blackboard_keys as keys
from toolsmith.executive.behaviours.base import BINDING_GATE_M, ExecutiveSettings, Services
from toolsmith.executive.behaviours.perceive import (
    PerceiveScene,
    ScanObjects,
    look_again,
    scan_targets,
)
from toolsmith.executive.behaviours.robot import told_positions
from toolsmith.executive.behaviours.score import ScoreObjects
from toolsmith.perception.scene_object import SceneObject
from toolsmith.perception.segmentation import (
    DeclaredObject,
    SegmentationConfig,
    declared_objects,
)
from toolsmith.worlds.catalogue import load_catalogue

Status = py_trees.common.Status
OBJECTS = ["metal_square", "tongs", "wood_comb"]
SCENARIO = small_scenario("cooking-flip-eggs", OBJECTS)


def _gather(
    robot: ScriptedRobot, hidden: set[str] | None = None
) -> tuple[list[py_trees.behaviour.Behaviour], Services, RecordingTrace]:
    trace = RecordingTrace()
    components = scripted_components(
        {"metal_square": {"flip": 0.9}, "tongs": {"handle": 0.8}},
        {"metal_square": ("metal", 0.05), "tongs": ("plastic", 0.05), "wood_comb": ("wood", 0.1)},
        {"metal_square": 7, "wood_comb": 3},
    )
    services = scripted_services(
        SCENARIO,
        robot,
        components,
        trace=trace,
        magnets={"metal_square": 1, "wood_comb": 1},
        jaws=load_catalogue()["tongs"].grasp_tool,
        hidden=hidden,
    )
    keys.reset_blackboard(services.grounded.task.initial_state)
    behaviours: list[py_trees.behaviour.Behaviour] = [
        PerceiveScene(),
        ScanObjects(),
        ScoreObjects(),
    ]
    for behaviour in behaviours:
        behaviour.setup(services=services)
    return behaviours, services, trace


def test_perceive_captures_then_segments_into_named_objects() -> None:
    robot = ScriptedRobot()
    (perceive, _, _), _, trace = _gather(robot, hidden={"wood_comb"})
    perceive.tick_once()
    assert perceive.status == Status.RUNNING and robot.log == ["capture"]
    assert blackboard().get(keys.SCENE) == {}
    perceive.tick_once()
    assert perceive.status == Status.SUCCESS
    assert sorted(blackboard().get(keys.SCENE)) == ["metal_square", "tongs"]
    (event,) = trace.of("perception")
    assert event["unmatched_objects"] == ["wood_comb"]
    assert perceive.feedback_message == "2 of 3 objects found"


def test_scans_run_one_after_the_other_and_a_miss_is_retried_over_the_top() -> None:
    robot = ScriptedRobot(scan_fails={"metal_square", "tongs"})
    (perceive, scan, _), services, trace = _gather(robot)
    perceive.tick_once()
    perceive.tick_once()
    scene = blackboard().get(keys.SCENE)
    places = {name: scan_targets(scene[name]) for name in OBJECTS}
    assert len(places["metal_square"]) == 2  # its top-face point is not its highest
    expected = [("metal_square", t) for t in places["metal_square"]]
    expected += [("tongs", t) for t in places["tongs"]] + [("wood_comb", places["wood_comb"][0])]
    statuses = []
    for _ in range(20):
        scan.tick_once()
        statuses.append(scan.status)
        if scan.status == Status.SUCCESS:
            break
    # each scan is 30 physics steps, 24 a tick: two ticks; then the arm goes home (the release
    # skill, 60 steps: three ticks), then done
    assert statuses == [Status.RUNNING] * (2 * len(expected) + 3) + [Status.SUCCESS]
    assert robot.log[-1] == "release"
    scans = [line for line in robot.log if line.startswith("scan")]
    assert scans == [f"scan {name} {target}" for name, target in expected]
    scene = blackboard().get(keys.SCENE)
    assert scene["wood_comb"].spectrum is not None and scene["tongs"].spectrum is None
    readings = trace.of("perception")[-1]["scans"]
    assert readings["tongs"]["scanned"] is False and readings["wood_comb"]["scanned"] is True
    assert readings["metal_square"]["target_m"] == list(places["metal_square"][1])
    assert services.clock.sim_s > 0


def test_score_takes_one_object_a_tick_and_publishes_the_live_scores() -> None:
    robot = ScriptedRobot(scan_fails={"tongs"})
    (perceive, scan, score), _, trace = _gather(robot)
    for behaviour in (perceive, scan):
        while behaviour.status != Status.SUCCESS:
            behaviour.tick_once()
    statuses = []
    for _ in range(4):
        score.tick_once()
        statuses.append(score.status)
    assert statuses == [Status.RUNNING] * 3 + [Status.SUCCESS]
    scores = blackboard().get(keys.SCORES)
    square, tongs, comb = (scores.features(n) for n in OBJECTS)
    assert square.shape["flip"] == 0.9 and square.grasps == 7 and square.magnets == 1
    assert tongs.handle == 0.8 and all(math.isinf(v) for v in tongs.material.values())
    assert comb.material["flip"] > 0.9 and comb.grasps == 3
    assert trace.of("scores")[0]["objects"]["tongs"]["seen"] is True


def test_scan_targets_are_inside_the_top_face_first_then_the_highest_point() -> None:
    # A plate's top face at 0.62 m seen as a grid, its near edge seen lower (a side face),
    # and one high point (a rim).
    xs, ys = np.meshgrid(np.arange(0.48, 0.52, 0.002), np.arange(0.18, 0.22, 0.002))
    top = np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, 0.62)])
    edge = np.arange(0.48, 0.52, 0.002)
    side = np.column_stack([edge, np.full(edge.size, 0.178), np.full(edge.size, 0.61)])
    rim = np.array([[0.521, 0.221, 0.624]])
    obj = SceneObject.from_points("plate", np.concatenate([top, side, rim]))
    first, second = scan_targets(obj)
    assert first[2] == second[2] == 0.624  # the height of the highest point
    assert abs(first[0] - 0.50) <= 0.004 and abs(first[1] - 0.20) <= 0.004  # inside the face
    assert second[:2] == (0.521, 0.221)


def test_interrupting_a_scan_brakes_it() -> None:
    robot = ScriptedRobot()
    (perceive, scan, _), _, _ = _gather(robot)
    perceive.tick_once()
    perceive.tick_once()
    scan.tick_once()
    scan.stop(Status.INVALID)
    skill = robot.skills[-1]
    # cancelled 24 steps into a 30-step scan with a 10-step brake: it comes to rest at its end
    assert skill.cancelled and skill.result is not None
    assert skill.sim_time_s == 30 / 240


def _first_look(
    places: dict[str, tuple[float, float, float]], sizes: dict[str, float], trace: RecordingTrace
) -> tuple[Services, dict[str, SceneObject]]:
    """Services whose segmenter sees cubes at ``places`` (moved by editing it), and a first look."""
    services = scripted_services(SCENARIO, ScriptedRobot(), scripted_components({}, {}),
                                 trace=trace)  # fmt: skip
    services.segmenter = world_segmenter(places, sizes)
    services.declared = tuple(DeclaredObject(name, places[name]) for name in OBJECTS)
    first = services.segmenter(None, services.declared)  # type: ignore[arg-type]
    return services, {o.name: o for o in first.scene_objects()}


def test_looking_again_binds_each_object_to_where_and_how_big_it_was_last_seen() -> None:
    # The big metal square and the small tongs swap places (nearly) while the arm works; the
    # declared priors are where they first were. Bound by the last view's places alone they
    # would swap names; with the last view's sizes they do not.
    places = {"metal_square": (0.30, 0.0, 0.62), "tongs": (0.36, 0.0, 0.62),
              "wood_comb": (0.5, 0.3, 0.62)}  # fmt: skip
    sizes = {"metal_square": 0.06, "tongs": 0.02, "wood_comb": 0.03}
    trace = RecordingTrace()
    services, scene = _first_look(places, sizes, trace)
    places.update(metal_square=(0.34, 0.0, 0.62), tongs=(0.31, 0.0, 0.62))
    sight = look_again(services, None, scene)  # type: ignore[arg-type]
    again = sight.scene
    assert len(sight.occupied) == 3 * 600  # every cluster's points
    assert float(np.ptp(again["metal_square"].points_world[:, 0])) > 0.05  # the big cube
    assert again["metal_square"].centroid[0] == pytest.approx(0.34, abs=0.005)
    assert again["tongs"].centroid[0] == pytest.approx(0.31, abs=0.005)
    (event,) = trace.of("perception")
    assert event["stage"] == "again" and event["unmatched_objects"] == []
    assert event["moved_m"]["metal_square"] == pytest.approx(0.04, abs=0.005)


def test_an_object_the_new_frame_does_not_show_keeps_its_view_marked_out_of_view() -> None:
    places = {"metal_square": (0.30, 0.0, 0.62), "tongs": (0.40, 0.1, 0.62),
              "wood_comb": (0.5, 0.3, 0.62)}  # fmt: skip
    sizes = dict.fromkeys(OBJECTS, 0.03)
    services, scene = _first_look(places, sizes, RecordingTrace())
    assert all(o.in_view for o in scene.values())
    places["tongs"] = (0.40, 0.45, 0.62)  # knocked 35 cm: beyond the gate and the far gate
    again = look_again(services, None, scene).scene  # type: ignore[arg-type]
    assert not again["tongs"].in_view
    assert again["tongs"].centroid[1] == pytest.approx(0.1, abs=0.005)  # its last view
    assert again["metal_square"].in_view and again["wood_comb"].in_view


def test_an_object_knocked_past_the_gate_is_found_again_in_a_cluster_of_its_size() -> None:
    places = {"metal_square": (0.30, 0.0, 0.62), "tongs": (0.40, 0.1, 0.62),
              "wood_comb": (0.5, 0.3, 0.62)}  # fmt: skip
    sizes = dict.fromkeys(OBJECTS, 0.03)
    trace = RecordingTrace()
    services, scene = _first_look(places, sizes, trace)
    places["tongs"] = (0.40, 0.30, 0.62)  # knocked 20 cm: beyond the binding's 8 cm gate
    again = look_again(services, None, scene).scene  # type: ignore[arg-type]
    assert again["tongs"].in_view
    assert again["tongs"].centroid[1] == pytest.approx(0.30, abs=0.005)
    (event,) = trace.of("perception")
    assert event["refound"] == {"tongs": {"how": "far", "from": None, "moved_m": 0.2}}


def test_the_robot_is_told_each_object_within_the_jitter_of_where_it_is() -> None:
    declared = declared_objects(SCENARIO)
    told = told_positions(declared, 0.02, seed=7)
    pairs = zip(declared, told, strict=True)
    offsets = [math.dist(a.position_m[:2], b.position_m[:2]) for a, b in pairs]
    assert all(0.0 < d <= 0.02 for d in offsets)
    assert [a.position_m[2] for a in told] == [a.position_m[2] for a in declared]
    assert told == told_positions(declared, 0.02, seed=7)
    assert told != told_positions(declared, 0.02, seed=8)
    assert told_positions(declared, 0.0, seed=7) == declared


def test_the_told_positions_jitter_stays_below_the_binding_gate() -> None:
    assert SegmentationConfig().gate_m == BINDING_GATE_M
    ExecutiveSettings(prior_jitter_m=0.079)
    with pytest.raises(ValueError, match=r"prior_jitter_m must be in \[0, 0.08\) m"):
        ExecutiveSettings(prior_jitter_m=BINDING_GATE_M)
