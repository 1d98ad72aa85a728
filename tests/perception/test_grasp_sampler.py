"""Antipodal grasps on shapes whose answers are known: plates, blocks, spheres, cylinders."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray

from toolsmith.perception.errors import PerceptionError, PointCloudError
from toolsmith.perception.grasp_sampler import GraspSamplerConfig, GraspSet, sample_antipodal_grasps
from toolsmith.perception.point_cloud import TablePlane
from toolsmith.worlds.object_spec import GraspTool

TONGS = GraspTool(jaw_width_m=0.03, jaw_depth_m=0.05)
"""The catalogue's tongs."""
STEP = 0.0015
CONE_SINE = math.sin(math.atan(GraspSamplerConfig().friction_coefficient))


def grid(low: float, high: float) -> NDArray:
    return np.arange(low, high + 1e-9, STEP)


def box_surface(hx: float, hy: float, hz: float) -> NDArray:
    """Points on the six faces of a box centred at the origin, every 1.5 mm."""
    half = (hx, hy, hz)
    faces = []
    for axis in range(3):
        a, b = (k for k in range(3) if k != axis)
        u, v = np.meshgrid(grid(-half[a], half[a]), grid(-half[b], half[b]))
        for sign in (-1.0, 1.0):
            face = np.zeros((u.size, 3))
            face[:, a], face[:, b], face[:, axis] = u.ravel(), v.ravel(), sign * half[axis]
            faces.append(face)
    return np.concatenate(faces)


def sphere_surface(radius: float, n: int = 6000) -> NDArray:
    directions = np.random.default_rng(1).normal(size=(n, 3))
    return np.asarray(radius * directions / np.linalg.norm(directions, axis=1, keepdims=True))


def cylinder_surface(radius: float, length: float) -> NDArray:
    """A closed cylinder along z centred at the origin."""
    angles = np.linspace(0, 2 * np.pi, int(2 * np.pi * radius / STEP), endpoint=False)
    theta, z = np.meshgrid(angles, grid(-length / 2, length / 2))
    side = np.column_stack(
        [radius * np.cos(theta.ravel()), radius * np.sin(theta.ravel()), z.ravel()]
    )
    x, y = np.meshgrid(grid(-radius, radius), grid(-radius, radius))
    inside = x**2 + y**2 <= radius**2
    caps = [
        np.column_stack([x[inside], y[inside], np.full(inside.sum(), s * length / 2)])
        for s in (-1, 1)
    ]
    return np.concatenate([side, *caps])


def axes_of(grasps: GraspSet) -> NDArray:
    return np.array([g.closing_axis for g in grasps.grasps])


def test_a_plate_thinner_than_the_opening_has_many_grasps_across_it() -> None:
    grasps = sample_antipodal_grasps(box_surface(0.04, 0.04, 0.0015), TONGS)
    assert grasps.count >= 100
    assert np.all(np.abs(axes_of(grasps)[:, 2]) >= math.cos(math.atan(0.5)))
    for grasp in grasps.grasps:
        assert grasp.width_m <= 0.0035
        assert grasp.depth_m <= TONGS.jaw_depth_m
        assert abs(grasp.approach @ grasp.closing_axis) < 1e-9
        assert grasp.cone_angle_deg <= math.degrees(math.atan(0.5)) + 1e-9


def test_the_jaw_depth_limits_grasps_to_the_rim_of_a_wide_plate() -> None:
    half = 0.08
    grasps = sample_antipodal_grasps(box_surface(half, half, 0.0015), TONGS)
    assert grasps.count > 20
    for grasp in grasps.grasps:
        # The part behind the contacts, back to the plate's edge along -approach, fits the jaws.
        centre, back = grasp.centre[:2], -grasp.approach[:2]
        to_edge = min(
            (half - centre[k] * np.sign(back[k])) / abs(back[k])
            for k in range(2)
            if abs(back[k]) > 1e-9
        )
        insertion = GraspSamplerConfig().min_insertion_m
        assert to_edge <= TONGS.jaw_depth_m - insertion + 0.002
        # The jaws' 1 cm band reaches the edge at or beyond the centre line's distance; exactly
        # there when the approach is square to the edge.
        assert grasp.depth_m >= to_edge + insertion - 0.003
        if np.max(np.abs(back)) > 0.99:
            assert grasp.depth_m == pytest.approx(to_edge + insertion, abs=0.003)
        assert np.max(np.abs(centre)) > half - TONGS.jaw_depth_m - 0.002
    narrow_throat = sample_antipodal_grasps(
        box_surface(half, half, 0.0015), GraspTool(jaw_width_m=0.03, jaw_depth_m=0.01)
    )
    assert 0 < narrow_throat.count < grasps.count


@pytest.mark.parametrize(
    ("name", "points"),
    [
        ("6 cm cube", box_surface(0.03, 0.03, 0.03)),
        ("10 cm sphere", sphere_surface(0.05)),
        ("4 cm cylinder", cylinder_surface(0.02, 0.1)),
    ],
)
def test_parts_thicker_than_the_opening_cannot_be_grasped(name: str, points: NDArray) -> None:
    assert sample_antipodal_grasps(points, TONGS).count == 0, name


def test_a_wide_enough_opening_grasps_the_cube_across_opposite_faces() -> None:
    cube = box_surface(0.02, 0.02, 0.02)
    assert sample_antipodal_grasps(cube, TONGS).count == 0
    grasps = sample_antipodal_grasps(cube, GraspTool(jaw_width_m=0.05, jaw_depth_m=0.05))
    assert grasps.count > 0
    for grasp in grasps.grasps:
        assert np.max(np.abs(grasp.closing_axis)) >= math.cos(math.atan(0.5))
        assert grasp.width_m >= 0.04 - 1e-9


def test_a_thin_cylinder_is_grasped_across_its_diameter() -> None:
    grasps = sample_antipodal_grasps(cylinder_surface(0.01, 0.1), TONGS)
    assert grasps.count >= 50
    axes = axes_of(grasps)
    assert np.all(np.abs(axes[:, 2]) <= CONE_SINE + 1e-9)
    widths = np.array([g.width_m for g in grasps.grasps])
    # Chords across a 2 cm circle within the cone, tilted at most atan(mu) along the axis.
    assert np.all(widths >= 0.02 * math.cos(math.atan(0.5)) - 0.002)
    assert np.all(widths <= 0.02 / math.cos(math.atan(0.5)) + 0.002)
    centres = np.array([g.centre for g in grasps.grasps])
    assert np.all(np.hypot(centres[:, 0], centres[:, 1]) < 0.004)


def test_approaching_along_a_stick_works_only_near_its_ends() -> None:
    stick = box_surface(0.125, 0.01, 0.01)
    grasps = sample_antipodal_grasps(stick, TONGS)
    endwise = [g for g in grasps.grasps if abs(g.approach[0]) > 0.99]
    sideways = [g for g in grasps.grasps if abs(g.approach[0]) < 0.01]
    assert endwise and sideways
    for grasp in endwise:
        # The stick runs back from the contacts to the end behind them.
        behind = 0.125 + grasp.centre[0] * np.sign(grasp.approach[0])
        assert behind <= TONGS.jaw_depth_m
    assert max(abs(g.centre[0]) for g in sideways) > 0.1


def test_a_partial_view_on_the_table_needs_the_support_plane() -> None:
    # Only the top of a 3 mm plate lying on z = 0 is seen, from a camera above it.
    x, y = np.meshgrid(grid(-0.04, 0.04), grid(-0.04, 0.04))
    top = np.column_stack([x.ravel(), y.ravel(), np.full(x.size, 0.003)])
    eye = np.array([0.3, 0.0, 0.7])
    table = TablePlane(np.array([0.0, 0.0, 1.0]), 0.0, 0)
    assert sample_antipodal_grasps(top, TONGS, viewpoint=eye).count == 0
    completed = sample_antipodal_grasps(top, TONGS, viewpoint=eye, support=table)
    assert completed.count >= 100
    assert np.all(np.abs(axes_of(completed)[:, 2]) > 0.99)
    # A block as tall as 6 cm on the table stays out of a 3 cm opening.
    block = box_surface(0.03, 0.03, 0.03) + np.array([0.0, 0.0, 0.03])
    visible = block[(block[:, 2] > 0.059) | (block[:, 0] > 0.029)]
    assert sample_antipodal_grasps(visible, TONGS, viewpoint=eye, support=table).count == 0


def test_the_sampler_is_seeded() -> None:
    plate = box_surface(0.04, 0.04, 0.0015)
    first = sample_antipodal_grasps(plate, TONGS, GraspSamplerConfig(seed=3))
    again = sample_antipodal_grasps(plate, TONGS, GraspSamplerConfig(seed=3))
    other = sample_antipodal_grasps(plate, TONGS, GraspSamplerConfig(seed=4))
    assert first.count == again.count
    for a, b in zip(first.grasps, again.grasps, strict=True):
        np.testing.assert_array_equal(a.contacts, b.contacts)
    assert {tuple(g.contacts[0]) for g in first.grasps} != {
        tuple(g.contacts[0]) for g in other.grasps
    }


def test_more_samples_find_more_distinct_grasps() -> None:
    plate = box_surface(0.04, 0.04, 0.0015)
    few = sample_antipodal_grasps(plate, TONGS, GraspSamplerConfig(samples=50))
    many = sample_antipodal_grasps(plate, TONGS, GraspSamplerConfig(samples=400))
    assert 0 < few.count < many.count
    coarse = sample_antipodal_grasps(plate, TONGS, GraspSamplerConfig(dedup_distance_m=0.02))
    assert coarse.count < many.count


def test_bad_input_is_rejected() -> None:
    with pytest.raises(PointCloudError, match="grasp points: expected at least 2 points"):
        sample_antipodal_grasps(np.zeros((1, 3)), TONGS)
    with pytest.raises(PointCloudError, match=r"expected shape \(N, 3\)"):
        sample_antipodal_grasps(np.zeros((5, 2)), TONGS)
    with pytest.raises(PerceptionError, match="friction_coefficient: expected > 0"):
        GraspSamplerConfig(friction_coefficient=0.0)
    with pytest.raises(PerceptionError, match="samples: expected >= 1"):
        GraspSamplerConfig(samples=0)
