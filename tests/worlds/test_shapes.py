from __future__ import annotations

import math

import numpy as np
import pytest

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.parts import Box, Cylinder, inertia_tensor, local_aabb, total_volume
from toolsmith.worlds.shapes import (
    comb,
    quaternion_about_axis,
    quaternion_multiply,
    ring,
    transformed,
    triangle,
    vessel,
)


def test_ring_closes_and_spans_its_radii() -> None:
    parts = ring(0.05, 0.04, 0.02, segments=8)
    assert len(parts) == 8 and all(isinstance(p, Box) and p.role == "wall" for p in parts)
    low, high = local_aabb(parts)
    assert high[0] == pytest.approx(0.05, abs=1e-9) and low[2] == pytest.approx(-0.01)
    # The outer corners of neighbouring boxes meet on the bisector, so the ring has no gap.
    box = parts[0]
    assert isinstance(box, Box)
    assert box.half_extents[0] == pytest.approx(0.05 * math.tan(math.pi / 8))


def test_vessel_stands_on_its_base_and_flares() -> None:
    parts = vessel(0.05, 0.06, 0.003, 0.004, segments=12, flare_deg=30.0)
    low, high = local_aabb(parts)
    assert low[2] == pytest.approx(0.0, abs=1e-9) and high[2] == pytest.approx(0.06, abs=2e-3)
    assert high[0] > 0.05 + 0.05 * math.tan(math.radians(30.0))
    assert isinstance(parts[0], Cylinder) and parts[0].role == "base"


def test_comb_and_triangle() -> None:
    parts = comb(0.1, 0.02, 0.004, teeth=5, tooth_length=0.03, tooth_width=0.005)
    assert [p.role for p in parts].count("tooth") == 5
    low, high = local_aabb(parts)
    assert low[1] == pytest.approx(-0.04) and high[0] - low[0] == pytest.approx(0.1)
    plate = triangle(0.1, 0.08, 0.01, strips=8)
    assert total_volume(plate) == pytest.approx(0.1 * 0.08 / 2 * 0.01)


def test_builders_reject_bad_parameters() -> None:
    with pytest.raises(ScenarioError, match=r"segments: expected an integer >= 3, got 2"):
        ring(0.05, 0.04, 0.02, segments=2)
    with pytest.raises(ScenarioError, match=r"base: expected a thickness in"):
        vessel(0.05, 0.01, 0.003, 0.02)
    with pytest.raises(ScenarioError, match=r"tooth_width: expected teeth \* width"):
        comb(0.01, 0.02, 0.004, teeth=5, tooth_length=0.03, tooth_width=0.005)


def test_transformed_composes_rotations() -> None:
    quarter = quaternion_about_axis((0.0, 0.0, 1.0), math.pi / 2)
    (moved,) = transformed(
        [Box(half_extents=(0.02, 0.01, 0.01), position=(0.1, 0.0, 0.0))], (0, 0, 1), quarter
    )
    assert np.allclose(moved.position, (0.0, 0.1, 1.0))
    assert np.allclose(
        quaternion_multiply(quarter, quarter), quaternion_about_axis((0, 0, 1), math.pi)
    )
    low, high = local_aabb([moved])
    assert np.allclose(high - low, (0.02, 0.04, 0.02))


def test_inertia_of_a_rod_about_its_end() -> None:
    rod = Cylinder(radius=0.001, length=1.0, position=(0.5, 0.0, 0.0),
                   quaternion=quaternion_about_axis((0.0, 1.0, 0.0), math.pi / 2))  # fmt: skip
    tensor = inertia_tensor([rod], 3.0)
    assert tensor[2, 2] == pytest.approx(3.0 / 3.0, rel=1e-4)  # m L^2 / 3
    assert tensor[0, 0] == pytest.approx(3.0 * 0.001**2 / 2.0)
