"""The props' moving parts read from the project's camera agree with the simulator's truth.

Each test builds the scenario's DIRECT world (the prop on the table, the fixed camera with its
depth noise), moves the moving part (drives the nail, turns the screw, moves the egg), renders
a frame and reads it; the truth only scores the reading.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pybullet as p
import pytest

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.prop_readings import PropReading, read_prop, read_props
from toolsmith.worlds.camera import look_at
from toolsmith.worlds.pose import Pose
from toolsmith.worlds.props import NailProp, PanProp, ScrewProp
from toolsmith.worlds.props.registry import ToldProp, told_params
from toolsmith.worlds.world import World


@pytest.fixture(scope="module")
def nail_world() -> Iterator[World]:
    with World.create("woodworking-hit-nail") as world:
        yield world


@pytest.fixture(scope="module")
def screw_world() -> Iterator[World]:
    with World.create("woodworking-screw-slot") as world:
        yield world


@pytest.fixture(scope="module")
def pan_world() -> Iterator[World]:
    with World.create("cooking-flip-eggs") as world:
        yield world


def _slot_error_deg(read: float, truth: float) -> float:
    """The angle between two slot directions (a slot is the same half a turn round), degrees."""
    return abs((math.degrees(read - truth) + 90.0) % 180.0 - 90.0)


@pytest.mark.parametrize("depth_m", [0.0, 0.008, 0.02])
def test_the_nail_heads_top_is_read_within_2_mm_also_after_it_was_driven(
    nail_world: World, depth_m: float
) -> None:
    nail = nail_world.props[0]
    assert isinstance(nail, NailProp)
    p.resetJointState(nail.body_id, 0, depth_m, physicsClientId=nail_world.client_id)
    reading = read_prop(nail_world.camera.capture(), told_params(nail))
    assert reading.why_not is None and reading.target_m is not None
    truth = np.asarray(nail.target_position())
    assert abs(reading.target_m[2] - truth[2]) < 0.002
    assert np.linalg.norm(reading.target_m[:2] - truth[:2]) < 1e-6  # the told nail axis
    p.resetJointState(nail.body_id, 0, 0.0, physicsClientId=nail_world.client_id)


@pytest.mark.parametrize("turn_deg", [0.0, 30.0, 60.0, 90.0, 125.0, -40.0])
def test_the_screw_slots_yaw_is_read_within_a_few_degrees(
    screw_world: World, turn_deg: float
) -> None:
    screw = screw_world.props[0]
    assert isinstance(screw, ScrewProp)
    cid = screw_world.client_id
    p.resetJointState(screw.body_id, 0, math.radians(turn_deg), physicsClientId=cid)
    reading = read_prop(screw_world.camera.capture(), told_params(screw))
    assert reading.slot_yaw_rad is not None
    assert _slot_error_deg(reading.slot_yaw_rad, screw.slot_yaw()) < 10.5
    p.resetJointState(screw.body_id, 0, 0.0, physicsClientId=cid)


def test_the_prior_does_not_pull_a_clear_fit(screw_world: World) -> None:
    screw = screw_world.props[0]
    assert isinstance(screw, ScrewProp)
    told = told_params(screw)
    frame = screw_world.camera.capture()
    # the prior does not pull a clear fit: the slot still reads at its true yaw
    for prior in (0.0, math.radians(80.0)):
        reading = read_prop(frame, told, prior)
        assert reading.slot_yaw_rad is not None
        assert _slot_error_deg(reading.slot_yaw_rad, screw.slot_yaw()) < 10.5


@pytest.mark.parametrize("offset_m", [(0.0, 0.0), (0.04, 0.0), (-0.03, 0.03), (0.0, -0.05)])
def test_the_eggs_centre_is_read_within_5_mm_after_it_moved(
    pan_world: World, offset_m: tuple[float, float]
) -> None:
    pan = pan_world.props[0]
    assert isinstance(pan, PanProp)
    cid = pan_world.client_id
    start = p.getBasePositionAndOrientation(pan.pancake_id, physicsClientId=cid)
    moved = np.asarray(start[0]) + np.array([offset_m[0], offset_m[1], 0.002])
    p.resetBasePositionAndOrientation(pan.pancake_id, moved.tolist(), start[1], physicsClientId=cid)
    for _ in range(60):
        p.stepSimulation(physicsClientId=cid)
    reading = read_props(pan_world.camera.capture(), [told_params(pan)])["pan"]
    assert reading.target_m is not None
    truth = np.asarray(pan.target_position())
    assert np.linalg.norm(reading.target_m[:2] - truth[:2]) < 0.005
    assert abs(reading.target_m[2] - truth[2]) < 0.002
    p.resetBasePositionAndOrientation(pan.pancake_id, start[0], start[1], physicsClientId=cid)


def test_a_frame_that_does_not_show_the_prop_says_why(nail_world: World) -> None:
    camera = nail_world.camera
    original = camera.T_world_camera.copy()
    try:
        camera.T_world_camera = look_at((0.5, 0.5, 1.3), (0.5, 0.9, 0.6))  # the table's far end
        frame = camera.capture()
    finally:
        camera.T_world_camera = original
    reading = read_prop(frame, told_params(nail_world.props[0]))
    assert reading.target_m is None and reading.why_not is not None
    assert "nail" in reading.why_not
    elsewhere = ToldProp("nail", Pose.from_xyz_yaw(0.5, 0.3, 0.6), nail_world.props[0].params)
    bare = read_prop(nail_world.camera.capture(), elsewhere)  # bare table at a wrong place
    assert bare.target_m is None and "only" in str(bare.why_not)


def test_an_unread_screw_keeps_the_yaw_read_before_as_the_next_prior(screw_world: World) -> None:
    told = told_params(screw_world.props[0])
    away = ToldProp("screw", Pose.from_xyz_yaw(0.5, 0.3, 0.6), told.params)  # nothing there
    frame = screw_world.camera.capture()
    before = PropReading("screw", np.array([0.5, 0.0, 0.65]), 1.2, 50)
    unread = read_props(frame, [away], {"screw": before})["screw"]
    assert unread.target_m is None and unread.last_yaw_rad == 1.2
    again = read_props(frame, [away], {"screw": unread})["screw"]
    assert again.last_yaw_rad == 1.2  # two occluded frames in a row keep it too
    assert read_props(frame, [away])["screw"].last_yaw_rad is None


def test_a_slot_yaw_a_hair_below_minus_a_quarter_turn_wraps_into_range() -> None:
    from toolsmith.perception.prop_readings import _half_turn

    wrapped = _half_turn(-1.5707963267948968)  # the modulo alone rounds it to +pi/2
    assert -math.pi / 2 <= wrapped < math.pi / 2
    assert math.isclose(abs(wrapped), math.pi / 2)
    assert math.isclose(_half_turn(math.radians(100.0)), math.radians(-80.0))


def test_a_reading_is_checked_on_construction(nail_world: World) -> None:
    with pytest.raises(PerceptionError, match="either a target or a reason"):
        PropReading("nail", None, None, 0)
    with pytest.raises(PerceptionError, match="only a screw"):
        PropReading("nail", np.zeros(3), 0.1, 5)
    with pytest.raises(PerceptionError, match="needs a slot yaw"):
        PropReading("screw", np.zeros(3), None, 5)
    with pytest.raises(PerceptionError, match="last_yaw_rad"):
        PropReading("screw", np.zeros(3), 0.1, 5, None, 0.2)
    with pytest.raises(PerceptionError, match="3 finite"):
        PropReading("pan", np.array([0.0, math.nan, 0.0]), None, 5)
    with pytest.raises(PerceptionError, match="no moving part"):
        read_prop(nail_world.camera.capture(), told_params_of_kind("pot"))


def told_params_of_kind(kind: str) -> ToldProp:
    """A told prop of ``kind`` at the table's middle with its default parameters."""
    from toolsmith.worlds.props.registry import PROP_KINDS

    return ToldProp(kind, Pose.from_xyz_yaw(0.5, 0.0, 0.6), PROP_KINDS[kind].params_type())
