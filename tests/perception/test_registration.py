"""Model registration: an upright model's turn and place recovered from a partial, noisy view."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.registration import (
    ModelFit,
    RegistrationConfig,
    _top,
    fit_model,
    model_points,
    object_model,
)
from toolsmith.worlds.catalogue import load_catalogue
from toolsmith.worlds.foreign import missing_families
from toolsmith.worlds.parts import Box, Cylinder, Sphere

HAMMER = (
    Box(half_extents=(0.10, 0.012, 0.01)),
    Box(position=(0.11, 0.0, 0.01), half_extents=(0.015, 0.035, 0.02)),
)
"""A handle with a head at one end: it looks different either way round."""

STICK = (Box(half_extents=(0.10, 0.012, 0.01)),)
"""A plain stick: it looks the same either way round."""


def _turn(yaw: float) -> NDArray[np.float64]:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _seen(parts: tuple[Box, ...], yaw: float, at: tuple[float, float, float]) -> NDArray:
    """What a camera above sees of the model placed at ``at`` turned by ``yaw``, with noise."""
    top = _top(model_points(parts, 0.002))
    rng = np.random.default_rng(3)
    seen = top @ _turn(yaw).T + np.asarray(at)
    return seen + rng.normal(0.0, 0.0007, seen.shape)


def _yaw_error(fit: ModelFit, yaw: float) -> float:
    return abs(math.degrees(math.remainder(fit.yaw_rad - yaw, math.tau)))


@pytest.mark.parametrize("yaw", [0.3, 2.0, -2.7])
def test_the_turn_and_place_of_a_hammer_are_found_from_its_top(yaw: float) -> None:
    at = (0.45, -0.1, 0.63)
    fit = fit_model(_seen(HAMMER, yaw, at), model_points(HAMMER))
    assert _yaw_error(fit, yaw) < 2.0
    assert np.linalg.norm(fit.position_m - np.asarray(at)) < 0.003
    assert fit.rms_m < 0.002 and fit.inlier_share > 0.95 and fit.top_unseen_share < 0.05
    assert np.allclose(fit.rotation, _turn(fit.yaw_rad))


def test_the_head_decides_which_way_round_whatever_the_prior() -> None:
    fit = fit_model(_seen(HAMMER, 0.4, (0.4, 0.0, 0.62)), model_points(HAMMER), 0.4 + math.pi)
    assert _yaw_error(fit, 0.4) < 2.0


@pytest.mark.parametrize("prior", [0.5, 0.5 + math.pi])
def test_a_stick_that_looks_alike_both_ways_takes_the_turn_nearest_the_prior(prior: float) -> None:
    fit = fit_model(_seen(STICK, 0.5, (0.4, 0.0, 0.62)), model_points(STICK), prior)
    assert _yaw_error(fit, prior) < 2.0


def test_points_of_something_else_fit_badly() -> None:
    ball = model_points((Sphere(radius=0.05),)) + np.array([0.4, 0.0, 0.65])
    fit = fit_model(ball, model_points(STICK))
    assert fit.inlier_share < 0.5


def test_a_trimmed_fit_finds_the_hammer_and_is_scored_on_the_points_it_kept() -> None:
    at = (0.45, -0.1, 0.63)
    seen = _seen(HAMMER, 0.3, at)
    stray = np.random.default_rng(5).uniform((0.3, -0.3, 0.60), (0.6, 0.1, 0.63), (40, 3))
    cloud = np.vstack([seen, stray])
    trimmed = fit_model(cloud, model_points(HAMMER), 0.3, keep_share=0.9)
    # trimming drops the rows at the ends too, so the fit may slide a few mm along the handle
    assert np.linalg.norm(trimmed.position_m - np.asarray(at)) < 0.005
    assert trimmed.inlier_share > 0.95  # of the kept points; the strays are left out
    assert fit_model(cloud, model_points(HAMMER), 0.3).inlier_share < 0.95


def test_model_points_lie_on_each_parts_surface() -> None:
    cylinder = Cylinder(radius=0.02, length=0.1, quaternion=(0.0, 0.7071068, 0.0, 0.7071068))
    points = model_points((cylinder,), 0.003)
    radial = np.linalg.norm(points[:, 1:], axis=1)  # the turned cylinder lies along x
    on_side = np.isclose(radial, 0.02, atol=1e-6)
    on_caps = np.isclose(np.abs(points[:, 0]), 0.05, atol=1e-6) & (radial <= 0.02 + 1e-6)
    assert np.all(on_side | on_caps) and on_side.any() and on_caps.any()
    sphere = model_points((Sphere(radius=0.03, position=(0.1, 0.0, 0.0)),))
    assert np.allclose(np.linalg.norm(sphere - (0.1, 0.0, 0.0), axis=1), 0.03)


def test_bad_input_is_an_error_naming_it() -> None:
    with pytest.raises(PerceptionError, match="no parts"):
        model_points(())
    with pytest.raises(PerceptionError, match="seen"):
        fit_model(np.zeros((2, 3)), model_points(STICK))
    with pytest.raises(PerceptionError, match="keep_share"):
        fit_model(np.zeros((5, 3)), model_points(STICK), keep_share=0.0)
    with pytest.raises(PerceptionError, match=r"RegistrationConfig\.seeds"):
        RegistrationConfig(seeds=0)
    with pytest.raises(PerceptionError, match="position_m"):
        ModelFit(np.array([0.0, math.nan, 0.0]), 0.0, 0.0, 1.0, 0.0)


@pytest.mark.skipif(bool(missing_families()), reason="foreign mesh folders absent (../shared/data)")
def test_a_foreign_objects_model_is_its_visual_mesh_inside_its_stand_in_boxes() -> None:
    spec = load_catalogue()["ycb_foam_brick"]
    points = object_model(spec)
    assert np.array_equal(points, object_model(spec))  # seeded
    low, high = spec.aabb_local
    assert np.all(points >= low - 0.002) and np.all(points <= high + 0.002)
    assert np.all(points.max(axis=0) - points.min(axis=0) > 0.5 * (high - low))
