"""``SceneObject``: what perception knows about one named object on the table.

The pose estimate comes from the object's visible points: the position is their centroid and
the orientation their principal axes (:func:`estimate_pose`). From a partial view both are
biased towards the camera; they locate and orient an object, they do not give its centre of
mass.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.point_cloud import as_points
from toolsmith.worlds.parts import rotation_matrix
from toolsmith.worlds.pose import Pose
from toolsmith.worlds.spectrometer import SpectrumReading


def principal_axes(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the (3, 3) float64 rotation whose columns are the points' principal axes.

    Column 0 is the direction of most spread, column 2 of least; each of the first two columns
    is signed so that its largest component is positive, and column 2 is their cross product
    (a right-handed frame), so the result is a function of the points alone.

    Args:
        points: (N, 3) float64 points, N >= 1, any frame, m.
    """
    centred = points - points.mean(axis=0)
    _, vectors = np.linalg.eigh(centred.T @ centred)
    axes = vectors[:, ::-1].copy()
    for column in range(2):
        axis = axes[:, column]
        axes[:, column] = axis * (1.0 if axis[np.argmax(np.abs(axis))] > 0 else -1.0)
    axes[:, 2] = np.cross(axes[:, 0], axes[:, 1])
    return np.asarray(axes, dtype=np.float64)


def estimate_pose(points: NDArray[np.float64]) -> Pose:
    """Return the pose estimate of an object: its points' centroid and principal axes.

    Args:
        points: (N, 3) float64 points, N >= 1, world frame, m.

    Returns:
        Position = centroid (m); orientation = :func:`principal_axes` as a quaternion (xyzw).

    Raises:
        PointCloudError: The points are not (N, 3), finite, N >= 1.
    """
    cloud = as_points(points, "estimate_pose: points", min_count=1)
    x, y, z, w = Rotation.from_matrix(principal_axes(cloud)).as_quat()
    cx, cy, cz = (float(v) for v in cloud.mean(axis=0))
    return Pose((cx, cy, cz), (float(x), float(y), float(z), float(w)))


def _frozen_features(features: Mapping[str, float]) -> Mapping[str, float]:
    """Return a read-only copy of a feature mapping after checking keys and values."""
    if not isinstance(features, Mapping):
        raise PerceptionError(f"SceneObject: features: expected a mapping, got {features!r}")
    frozen: dict[str, float] = {}
    for key, value in features.items():
        if not isinstance(key, str) or not key:
            raise PerceptionError(
                f"SceneObject: features: expected non-empty str keys, got {key!r}"
            )
        if isinstance(value, bool) or not isinstance(value, int | float | np.floating):
            raise PerceptionError(
                f"SceneObject: features[{key!r}]: expected a number, got {value!r}"
            )
        if not math.isfinite(float(value)):
            raise PerceptionError(f"SceneObject: features[{key!r}]: expected finite, got {value}")
        frozen[key] = float(value)
    return MappingProxyType(frozen)


@dataclass(frozen=True, eq=False)
class SceneObject:
    """One perceived object, bound to its planning symbol.

    Attributes:
        name: The object's name as the scenario declares it (the planning symbol's object).
        points_world: (N, 3) float64 points seen on the object (N >= 1), world frame, m;
            read-only.
        pose: The pose estimate (world frame): centroid of ``points_world`` and its principal
            axes (see :func:`estimate_pose`), unless given otherwise.
        spectrum: The spectrometer reading of the object, or None before it is scanned.
        material: The estimated material (e.g. ``"metal"``), or None when unknown.
        material_confidence: Confidence in ``material``, in [0, 1]; 0 when it is None.
        features: Named scalar features (shape scores, grasp counts, ...); a read-only copy.
        in_view: Whether the latest camera frame showed the object (False: ``points_world``
            are from an earlier look, the object was not found again).
    """

    name: str
    points_world: NDArray[np.float64]
    pose: Pose
    spectrum: SpectrumReading | None = None
    material: str | None = None
    material_confidence: float = 0.0
    features: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    in_view: bool = True

    def __post_init__(self) -> None:
        """Check every field; store read-only copies of the points and features.

        Raises:
            PerceptionError: Naming the field and what was expected (``PointCloudError`` for
                the points).
        """
        if not isinstance(self.name, str) or not self.name:
            raise PerceptionError(f"SceneObject: name: expected a non-empty str, got {self.name!r}")
        where = f"SceneObject {self.name!r}"
        points = as_points(self.points_world, f"{where}: points_world", min_count=1)
        object.__setattr__(self, "points_world", points)
        if not isinstance(self.pose, Pose):
            raise PerceptionError(f"{where}: pose: expected a worlds.pose.Pose, got {self.pose!r}")
        if self.spectrum is not None and not isinstance(self.spectrum, SpectrumReading):
            raise PerceptionError(
                f"{where}: spectrum: expected a SpectrumReading or None, got {self.spectrum!r}"
            )
        if self.material is not None and (not isinstance(self.material, str) or not self.material):
            raise PerceptionError(
                f"{where}: material: expected a non-empty str or None, got {self.material!r}"
            )
        confidence = self.material_confidence
        if isinstance(confidence, bool) or not isinstance(confidence, int | float | np.floating):
            raise PerceptionError(
                f"{where}: material_confidence: expected a number, got {confidence!r}"
            )
        if not 0.0 <= float(confidence) <= 1.0:
            raise PerceptionError(
                f"{where}: material_confidence: expected in [0, 1], got {confidence}"
            )
        if self.material is None and confidence != 0.0:
            raise PerceptionError(
                f"{where}: material_confidence: expected 0 without a material, got {confidence}"
            )
        object.__setattr__(self, "material_confidence", float(confidence))
        object.__setattr__(self, "features", _frozen_features(self.features))

    @classmethod
    def from_points(
        cls,
        name: str,
        points_world: NDArray[np.float64],
        spectrum: SpectrumReading | None = None,
        material: str | None = None,
        material_confidence: float = 0.0,
        features: Mapping[str, float] | None = None,
    ) -> SceneObject:
        """Return a scene object whose pose is estimated from its points.

        Args:
            name: The declared object name.
            points_world: (N, 3) float64 points, world frame, m.
            spectrum: Its spectrum, if read.
            material: Its estimated material, if known.
            material_confidence: Confidence in the material, in [0, 1].
            features: Named scalar features.

        Raises:
            PerceptionError: On any invalid field.
        """
        pose = estimate_pose(points_world)
        return cls(
            name, points_world, pose, spectrum, material, material_confidence, features or {}
        )

    @property
    def centroid(self) -> NDArray[np.float64]:
        """(3,) float64 mean of ``points_world``, world frame, m."""
        return np.asarray(self.points_world.mean(axis=0), dtype=np.float64)

    @property
    def axes(self) -> NDArray[np.float64]:
        """(3, 3) float64 rotation of the pose; columns are its x, y, z axes in the world frame."""
        return rotation_matrix(self.pose.quaternion)

    @property
    def extents_m(self) -> NDArray[np.float64]:
        """(3,) float64 extents of ``points_world`` along the pose's axes (m)."""
        local = (self.points_world - np.asarray(self.pose.position)) @ self.axes
        return np.asarray(local.max(axis=0) - local.min(axis=0), dtype=np.float64)
