"""The skills' pure parts: attachment rules, result types, the cancel token, frame arithmetic."""

from __future__ import annotations

import math

import numpy as np
import pytest

from toolsmith.manipulation.skills import SKILLS, CancelToken, SkillResult
from toolsmith.manipulation.skills import attachments as rules
from toolsmith.manipulation.skills.geometry import (
    axis_angle,
    best_yaw,
    matrix,
    quaternion,
    rotation_angle,
    rotation_between,
    top_down,
)
from toolsmith.manipulation.skills.keyframes import Keyframe
from toolsmith.manipulation.skills.shape import part_samples
from toolsmith.worlds.catalogue import load_catalogue

CATALOGUE = load_catalogue()


@pytest.mark.parametrize(
    ("handle", "kind"),
    [
        ("screwdriver_large", "pierce"),
        ("screwdriver_small", "pierce"),
        ("pliers", "grasp"),
        ("tongs", "grasp"),
        ("wood_long_endPoint", "magnetic"),
        ("metal_square", "magnetic"),
    ],
)
def test_the_handle_decides_the_kind(handle: str, kind: str) -> None:
    assert rules.join_kind(CATALOGUE[handle]) == kind


def test_screwdriver_tip_points_along_its_shaft() -> None:
    tip = rules.tip_of(CATALOGUE["screwdriver_large"])
    assert tip is not None
    np.testing.assert_allclose(tip.axis, [1.0, 0.0, 0.0], atol=1e-9)
    assert tip.point[0] == pytest.approx(float(CATALOGUE["screwdriver_large"].aabb_local[1][0]))
    assert rules.tip_of(CATALOGUE["tongs"]) is None


def test_jaws_of_pliers_and_tongs() -> None:
    pliers, tongs = rules.jaws_of(CATALOGUE["pliers"]), rules.jaws_of(CATALOGUE["tongs"])
    assert pliers is not None and tongs is not None
    assert (pliers.width_m, pliers.depth_m) == (0.02, 0.025)
    np.testing.assert_allclose(np.abs(tongs.closing), [0.0, 1.0, 0.0])
    np.testing.assert_allclose(tongs.depth, [1.0, 0.0, 0.0], atol=1e-9)
    assert rules.jaws_of(CATALOGUE["screwdriver_small"]) is None


def test_jaw_grip_takes_the_thin_axis_and_prefers_the_short_side() -> None:
    tongs = rules.jaws_of(CATALOGUE["tongs"])
    assert tongs is not None
    claw = rules.jaw_grips(CATALOGUE["plastic_claw"], tongs)[0]
    assert claw.thin_axis == 2 and claw.thickness_m == pytest.approx(0.01)
    assert claw.length_m == pytest.approx(0.045)  # the rake head lies across the tool
    stick = rules.jaw_grips(CATALOGUE["wood_long_endPoint"], tongs)[0]
    assert stick.length_m == pytest.approx(0.25)  # too narrow across: taken by its end
    assert stick.cover_m == pytest.approx(tongs.depth_m)


def test_strengths_follow_the_documented_rules() -> None:
    tongs, square = CATALOGUE["tongs"], CATALOGUE["metal_square"]
    expected = 2.0 * tongs.friction * square.friction * rules.CLAMP_FORCE_N["tongs"]
    assert rules.clamp_strength(tongs, square) == pytest.approx(expected)
    assert rules.pierce_strength(CATALOGUE["yellow_foam"]) == rules.PIERCE_STRENGTH_N["foam"]
    assert rules.pierce_strength(CATALOGUE["square_cardboard"]) == rules.PIERCE_STRENGTH_N["paper"]


@pytest.mark.parametrize(
    ("name", "normal"),
    [
        ("wood_long_endPoint", (1.0, 0.0, 0.0)),  # the end face of the stick
        ("wood_long_midPoint", (0.0, 0.0, 1.0)),  # its top face
        ("metal_square", (0.0, 0.0, 1.0)),
    ],
)
def test_magnet_surface_normals(name: str, normal: tuple[float, float, float]) -> None:
    spec = CATALOGUE[name]
    np.testing.assert_allclose(rules.surface_normal(spec.parts, spec.magnets[0]), normal, atol=1e-9)


def test_part_samples_cover_the_bounding_box() -> None:
    spec = CATALOGUE["coin"]
    points = part_samples(spec)
    low, high = spec.aabb_local
    np.testing.assert_allclose(points.min(axis=0), low, atol=1e-9)
    np.testing.assert_allclose(points.max(axis=0), high, atol=1e-9)


def test_rotation_helpers_round_trip() -> None:
    rotation = axis_angle((1.0, 2.0, 3.0), 2.5)
    np.testing.assert_allclose(matrix(quaternion(rotation)), rotation, atol=1e-9)
    turn = rotation_between((0.0, 0.0, 1.0), (0.0, 0.0, -1.0), fallback_axis=(1.0, 0.0, 0.0))
    np.testing.assert_allclose(turn @ [0.0, 0.0, 1.0], [0.0, 0.0, -1.0], atol=1e-9)
    assert rotation_angle(turn) == pytest.approx(math.pi)
    for yaw in (-2.5, 0.0, 1.2):
        tilted = top_down(yaw) @ axis_angle((0.0, 1.0, 0.0), 0.3)
        assert best_yaw(tilted) == pytest.approx(yaw)


def test_keyframe_gives_the_wrist_the_rest_of_a_turn() -> None:
    wanted = top_down(0.4) @ axis_angle((0.0, 1.0, 0.0), math.pi / 2)
    keyframe = Keyframe.for_frame((0.5, 0.0, 0.9), wanted, yaw_reference=0.0)
    assert keyframe.yaw == pytest.approx(0.4)
    np.testing.assert_allclose(keyframe.frame()[1], wanted, atol=1e-9)
    assert rotation_angle(matrix(keyframe.wrist)) == pytest.approx(math.pi / 2)
    far = Keyframe.for_frame((0.5, 0.0, 0.9), top_down(3.0), yaw_reference=0.0)
    assert abs(far.yaw) <= math.pi / 2  # the hand turns at most a quarter; the wrist the rest
    np.testing.assert_allclose(far.frame()[1], top_down(3.0), atol=1e-9)


def test_skill_result_is_validated_and_frozen() -> None:
    result = SkillResult(True, "ok", {"depth_mm": 7}, duration_s=1.0, sim_time_s=6.0)
    assert result.measured["depth_mm"] == 7.0
    assert result.real_time_factor == pytest.approx(6.0)
    with pytest.raises(TypeError):
        result.measured["x"] = 1.0  # type: ignore[index]
    with pytest.raises(ValueError, match="reason must not be empty"):
        SkillResult(False, "")
    with pytest.raises(ValueError, match="non-finite"):
        SkillResult(True, "ok", {"x": math.inf})
    assert SkillResult(False, "cancelled while lifting").cancelled


def test_cancel_token_trips_after_its_time() -> None:
    token = CancelToken(after_sim_s=1.0)
    assert not token.due(0.5)
    assert token.due(1.0) and token.cancelled
    manual = CancelToken()
    manual.cancel()
    assert manual.due(0.0)
    with pytest.raises(ValueError, match="after_sim_s"):
        CancelToken(after_sim_s=-1.0)


def test_skill_registry_names_the_four_skills() -> None:
    assert set(SKILLS) == {"scan", "join", "use", "release"}
