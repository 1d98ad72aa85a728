"""SceneObject: the pose from principal axes, validation, read-only fields."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray

from toolsmith.perception.errors import PerceptionError, PointCloudError
from toolsmith.perception.scene_object import SceneObject, estimate_pose, principal_axes
from toolsmith.worlds.pose import Pose
from toolsmith.worlds.spectrometer import SpectrumReading


def slab(yaw: float, centre: tuple[float, float, float] = (0.5, 0.1, 0.62)) -> NDArray:
    """Points filling a 10 x 4 x 2 cm box, rotated by ``yaw`` about z and moved to ``centre``."""
    rng = np.random.default_rng(4)
    local = rng.uniform(-1, 1, (4000, 3)) * (0.05, 0.02, 0.01)
    c, s = math.cos(yaw), math.sin(yaw)
    rotation = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return np.asarray(local @ rotation.T + centre)


def test_the_pose_is_the_centroid_and_the_principal_axes() -> None:
    points = slab(math.radians(30))
    obj = SceneObject.from_points("metal_square", points)
    np.testing.assert_allclose(obj.pose.position, points.mean(axis=0))
    np.testing.assert_allclose(obj.centroid, points.mean(axis=0))
    long_axis = obj.axes[:, 0]
    assert abs(long_axis @ (math.cos(math.radians(30)), math.sin(math.radians(30)), 0)) > 0.999
    assert abs(obj.axes[:, 2] @ (0, 0, 1)) > 0.999
    np.testing.assert_allclose(obj.extents_m, (0.1, 0.04, 0.02), atol=0.002)
    np.testing.assert_allclose(obj.axes @ obj.axes.T, np.eye(3), atol=1e-9)
    assert np.linalg.det(obj.axes) == pytest.approx(1.0)


def test_the_axes_do_not_depend_on_the_point_order() -> None:
    points = slab(1.0)
    shuffled = np.random.default_rng(0).permutation(points)
    first, second = estimate_pose(points), estimate_pose(shuffled)
    np.testing.assert_allclose(first.quaternion, second.quaternion, atol=1e-9)
    axes = principal_axes(points)
    # Each of the first two axes has its largest component positive.
    for column in range(2):
        assert axes[np.argmax(np.abs(axes[:, column])), column] > 0


def test_arrays_and_features_are_read_only_copies() -> None:
    points = slab(0.0)
    features = {"grasps": 12}
    obj = SceneObject.from_points("a", points, features=features)
    points[0] = 99.0
    features["grasps"] = 0
    assert obj.points_world[0, 0] != 99.0
    assert obj.features["grasps"] == 12.0
    assert isinstance(obj.features["grasps"], float)
    with pytest.raises(ValueError, match="read-only"):
        obj.points_world[0, 0] = 1.0
    with pytest.raises(TypeError):
        obj.features["grasps"] = 1.0  # type: ignore[index]


def test_a_material_and_spectrum_may_be_attached() -> None:
    spectrum = SpectrumReading(np.arange(740.0, 750.0), np.full(10, 0.4))
    obj = SceneObject.from_points(
        "coin", slab(0.0), spectrum=spectrum, material="metal", material_confidence=0.8
    )
    assert obj.spectrum is spectrum
    assert (obj.material, obj.material_confidence) == ("metal", 0.8)


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"name": ""}, PerceptionError, "name: expected a non-empty str"),
        ({"points_world": np.zeros((4, 2))}, PointCloudError, r"expected shape \(N, 3\)"),
        ({"points_world": np.zeros((0, 3))}, PointCloudError, "at least 1 points, got 0"),
        ({"points_world": np.full((2, 3), np.inf)}, PointCloudError, "expected finite"),
        ({"pose": (0, 0, 0)}, PerceptionError, "pose: expected a worlds.pose.Pose"),
        ({"spectrum": [0.1, 0.2]}, PerceptionError, "spectrum: expected a SpectrumReading"),
        ({"material": ""}, PerceptionError, "material: expected a non-empty str or None"),
        ({"material_confidence": 0.5}, PerceptionError, "expected 0 without a material"),
        (
            {"material": "wood", "material_confidence": 1.5},
            PerceptionError,
            r"material_confidence: expected in \[0, 1\]",
        ),
        ({"features": {"x": math.nan}}, PerceptionError, r"features\['x'\]: expected finite"),
        ({"features": {"x": True}}, PerceptionError, r"features\['x'\]: expected a number"),
        ({"features": {3: 1.0}}, PerceptionError, "expected non-empty str keys"),
    ],
)
def test_bad_fields_are_named(
    kwargs: dict[str, object], error: type[Exception], message: str
) -> None:
    fields: dict[str, object] = {
        "name": "obj",
        "points_world": np.zeros((3, 3)),
        "pose": Pose(),
        **kwargs,
    }
    with pytest.raises(error, match=message):
        SceneObject(**fields)  # type: ignore[arg-type]
