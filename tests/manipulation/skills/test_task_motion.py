"""Tests of manipulation.skills.task_motion: the rotations and headings the motions share."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray

from toolsmith.manipulation.skills.geometry import axis_angle
from toolsmith.manipulation.skills.shape import PartShape
from toolsmith.manipulation.skills.task_motion import (
    COMFORT_BAND_M,
    across,
    comfortable_heading,
    hanging,
    leaned,
    yawed,
)
from toolsmith.manipulation.skills.transport import COMFORT_RADIUS_M

X, Y, Z = np.eye(3)


def _bar(centre: tuple[float, float, float] = (0.0, 0.0, 0.1)) -> PartShape:
    """A flat bar 0.2 m long along the hand frame's x, 0.04 m wide along y, around ``centre``."""
    xs, ys = np.meshgrid(np.linspace(-0.1, 0.1, 21), np.linspace(-0.02, 0.02, 5))
    points = np.column_stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)]) + np.asarray(centre)
    return PartShape(points, np.asarray(centre), np.asarray(centre), np.eye(3),
                     np.array([0.2, 0.04, 0.0]))  # fmt: skip


def _parallel(a: NDArray[np.float64], b: NDArray[np.float64]) -> bool:
    """Whether ``a`` and ``b`` point along the same line (either way)."""
    return bool(abs(abs(float(a @ b)) - np.linalg.norm(a) * np.linalg.norm(b)) < 1e-9)


def test_yawed_turns_about_world_z() -> None:
    rotation = axis_angle(X, 0.3)
    turned = yawed(rotation, math.pi / 2)
    np.testing.assert_allclose(turned, axis_angle(Z, math.pi / 2) @ rotation, atol=1e-12)
    np.testing.assert_allclose(yawed(np.eye(3), math.pi / 2) @ X, Y, atol=1e-12)
    np.testing.assert_allclose(turned @ rotation.T @ Z, Z, atol=1e-12)


@pytest.mark.parametrize("frame_angle", [0.0, 0.7, -2.0])
def test_hanging_points_the_part_straight_below_the_grip(frame_angle: float) -> None:
    frame = axis_angle((1.0, 1.0, 0.0), frame_angle)
    shape = _bar(centre=(0.15, 0.0, 0.05))
    down = hanging(frame, shape) @ shape.centre
    np.testing.assert_allclose(down, [0.0, 0.0, -np.linalg.norm(shape.centre)], atol=1e-12)


@pytest.mark.parametrize("direction_deg", [0.0, 45.0, 90.0, 170.0, -60.0])
def test_across_lays_the_widest_axis_across_the_direction(direction_deg: float) -> None:
    shape = _bar()
    direction = np.array([math.cos(math.radians(direction_deg)),
                          math.sin(math.radians(direction_deg)), 0.0])  # fmt: skip
    rotation = across(shape, np.eye(3), direction)
    wide = shape.width_axis(rotation)
    assert abs(float(wide @ direction)) < 1e-9
    assert _parallel(wide, np.cross(Z, direction))
    # Only a yaw, and never more than a quarter turn.
    np.testing.assert_allclose(rotation @ Z, Z, atol=1e-12)
    assert abs(math.atan2(rotation[1, 0], rotation[0, 0])) <= math.pi / 2 + 1e-9


def test_leaned_tilts_the_top_of_the_tool_toward_the_direction() -> None:
    angle = math.radians(25.0)
    up = leaned(np.eye(3), X, angle) @ Z
    np.testing.assert_allclose(up, [math.sin(angle), 0.0, math.cos(angle)], atol=1e-12)
    np.testing.assert_allclose(leaned(np.eye(3), Y, 0.0), np.eye(3), atol=1e-12)


def test_a_comfortable_current_heading_is_kept() -> None:
    heading = comfortable_heading((0.6, 0.0, 0.1), 0.1, np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(heading, X, atol=1e-12)


def test_the_comfortable_heading_nearest_the_current_one_wins() -> None:
    # With the tool reaching 0.4 m onto (0.9, 0), headings within about 40 degrees of +x keep
    # the hand in the band; from +y, the nearest 30 degree step inside it is 30 degrees.
    target, reach = (0.9, 0.0, 0.1), 0.4
    heading = comfortable_heading(target, reach, np.array([0.0, 1.0, 0.0]))
    np.testing.assert_allclose(heading, [math.cos(math.pi / 6), 0.5, 0.0], atol=1e-12)
    hand = np.asarray(target) - heading * reach
    assert abs(math.hypot(hand[0], hand[1]) - COMFORT_RADIUS_M) <= COMFORT_BAND_M
    assert abs(float(np.linalg.norm(heading)) - 1.0) < 1e-12 and heading[2] == 0.0
