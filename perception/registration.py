"""Where a known object lies: its model registered to the points the camera saw of it.

The robot is told each object's name, so it knows the object's model (the catalogue spec's
parts, or a foreign object's visual mesh); it does not know where the object lies. An object
on the table rests as it was authored (upright), so its pose is a turn about the vertical and a
position: :func:`fit_model` finds them by iterative closest points from the seen points to
points on the model's surface (:func:`model_points`), started from several turns, and keeps the
start whose fit leaves the fewest seen points far from the model and the least of the model's
top unseen. A long handle seen from above looks alike both ways round; the model's own shape
(a head, a flat end) tells them apart where it shows, else the turn nearest ``prior_yaw``.

The fit's residuals are returned with the pose: a caller decides whether the fit is good enough
to act on (an object knocked over does not fit its upright model).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.point_cloud import as_points
from toolsmith.worlds.meshes import MeshGeometry, read_obj_triangles
from toolsmith.worlds.object_spec import ObjectSpec
from toolsmith.worlds.parts import Box, Cylinder, Part, Sphere, rotation_matrix

MODEL_SPACING_M = 0.003
"""Spacing of the points sampled on a model's surface (m)."""

TOP_CELL_M = 0.004
"""Side of the horizontal cells in which the model's highest point is its top (m)."""


@dataclass(frozen=True)
class RegistrationConfig:
    """Settings of :func:`fit_model`.

    Attributes:
        seeds: Turns tried as starts, evenly spread (plus the seen points' long axis both ways).
        iterations: Most closest-point iterations per start.
        tolerance_m: A start stops when its pose moves less than this (m and rad) in an iteration.
        inlier_m: A seen point this close to the model surface counts as explained (m).
        tie_m: Starts whose scores differ by less than this are alike; the prior turn decides (m).
        sample: Most seen points the starts iterate on (an even, seeded subset); the best start
            is then refined on every point.
    """

    seeds: int = 8
    iterations: int = 40
    tolerance_m: float = 1e-5
    inlier_m: float = 0.004
    tie_m: float = 0.0008
    sample: int = 300

    def __post_init__(self) -> None:
        """Check the settings.

        Raises:
            PerceptionError: A non-positive setting.
        """
        for name in self.__dataclass_fields__:
            if not getattr(self, name) > 0:
                raise PerceptionError(
                    f"RegistrationConfig.{name}: expected > 0, got {getattr(self, name)}"
                )


@dataclass(frozen=True)
class ModelFit:
    """A model registered to the seen points.

    Attributes:
        position_m: (3,) float64 the object frame's origin in the world (m).
        yaw_rad: The object's turn about the world's vertical, in (-pi, pi].
        rms_m: Root mean square distance of the seen points to the fitted model (m).
        inlier_share: Share of the seen points within ``inlier_m`` of the fitted model.
        top_unseen_share: Share of the fitted model's top that no seen point lies above or near
            (m); high when the model is placed where nothing was seen.
    """

    position_m: NDArray[np.float64]
    yaw_rad: float
    rms_m: float
    inlier_share: float
    top_unseen_share: float

    def __post_init__(self) -> None:
        """Check the fields and store a read-only position.

        Raises:
            PerceptionError: A position that is not 3 finite numbers, or a non-finite turn.
        """
        position = np.array(self.position_m, dtype=np.float64).reshape(-1)
        if position.shape != (3,) or not np.isfinite(position).all():
            raise PerceptionError(
                f"ModelFit: position_m: expected 3 finite numbers, got {position}"
            )
        if not math.isfinite(self.yaw_rad):
            raise PerceptionError(
                f"ModelFit: yaw_rad: expected a finite number, got {self.yaw_rad}"
            )
        position.setflags(write=False)
        object.__setattr__(self, "position_m", position)

    @property
    def rotation(self) -> NDArray[np.float64]:
        """The (3, 3) rotation of the object frame in the world (a turn about z)."""
        return _turn(self.yaw_rad)


def model_points(parts: Sequence[Part], spacing_m: float = MODEL_SPACING_M) -> NDArray[np.float64]:
    """Return (N, 3) float64 points on the surface of ``parts``, in the object frame (m).

    Raises:
        PerceptionError: No parts, or a spacing that is not positive.
    """
    if not parts:
        raise PerceptionError("model_points: the object has no parts")
    if not spacing_m > 0:
        raise PerceptionError(f"model_points: spacing_m: expected > 0, got {spacing_m}")
    sampled = []
    for part in parts:
        local = _surface(part, spacing_m)
        sampled.append(local @ part.rotation().T + np.asarray(part.position))
    return np.concatenate(sampled)


MESH_POINTS = 4000
"""Points sampled on a mesh object's visual surface for its model."""


def object_model(spec: ObjectSpec) -> NDArray[np.float64]:
    """Return the model points (N, 3) of an object, in its object frame (m).

    A catalogue object's are on its parts (:func:`model_points`); a foreign object's on the
    visual mesh the camera sees (its stand-in boxes bound it, but its surface is the mesh's).
    """
    if spec.mesh is None:
        return model_points(spec.parts)
    return mesh_points(spec.mesh)


def mesh_points(mesh: MeshGeometry, count: int = MESH_POINTS) -> NDArray[np.float64]:
    """Return ``count`` points spread over a mesh's triangles by area, in the object frame (m).

    Placed as the body is built: scaled, turned by the mesh's orientation, moved to its origin.
    The spread is seeded, so the same mesh gives the same points.

    Raises:
        PerceptionError: A mesh without area.
    """
    vertices, triangles = read_obj_triangles(Path(mesh.visual_file))
    placed = (vertices * np.asarray(mesh.scale)) @ rotation_matrix(mesh.orientation).T
    placed += np.asarray(mesh.origin)
    a, b, c = (placed[triangles[:, k]] for k in range(3))
    areas = np.linalg.norm(np.cross(b - a, c - a), axis=1) / 2.0
    if not areas.sum() > 0:
        raise PerceptionError(f"mesh_points: {mesh.visual_file} has no area")
    rng = np.random.default_rng(0)
    picks = rng.choice(len(areas), size=count, p=areas / areas.sum())
    u, v = rng.uniform(size=(2, count))
    flip = u + v > 1.0
    u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
    return a[picks] + u[:, None] * (b - a)[picks] + v[:, None] * (c - a)[picks]


def fit_model(
    seen: NDArray[np.float64],
    model: NDArray[np.float64],
    prior_yaw: float | None = None,
    config: RegistrationConfig | None = None,
    keep_share: float = 1.0,
) -> ModelFit:
    """Register the upright ``model`` to the ``seen`` points of one object.

    With ``keep_share`` < 1 the fit is trimmed: each iteration aligns only that share of the
    points, those nearest the model, and the fit is scored on them (its ``rms_m`` and
    ``inlier_share`` are of them), so points of something else in the cluster do not drag it
    (it may slide a few mm along a long part, whose end rows it drops too).

    Args:
        seen: (N, 3) float64 points the camera saw on the object, world frame, m (N >= 3).
        model: (M, 3) float64 points on the model's surface, object frame, m (:func:`model_points`).
        prior_yaw: The turn believed before this look (rad), if any: breaks ties between alike fits.
        config: Settings; default :class:`RegistrationConfig`.
        keep_share: The share of the points each iteration aligns, in (0, 1] (1: all of them).

    Returns:
        The best fit over the starts.

    Raises:
        PerceptionError: Too few or malformed points, or a share outside (0, 1].
    """
    if not 0.0 < keep_share <= 1.0:
        raise PerceptionError(f"fit_model: keep_share: expected in (0, 1], got {keep_share}")
    cfg = config or RegistrationConfig()
    cloud = as_points(seen, "fit_model: seen", min_count=3)
    shape = as_points(model, "fit_model: model", min_count=3)
    tree = cKDTree(shape)
    top = _top(shape)
    few = _subset(cloud, cfg.sample)
    starts = _starts(cloud, cfg.seeds)
    fits = [_refine(few, shape, tree, top, (yaw, None), cfg, keep_share) for yaw in starts]
    best = _best(fits, prior_yaw, cfg)
    start = (best.yaw_rad, best.position_m)
    return _refine(cloud, shape, tree, top, start, cfg, keep_share)


def _subset(cloud: NDArray[np.float64], count: int) -> NDArray[np.float64]:
    """At most ``count`` of the points, evenly spread over their order (deterministic)."""
    if len(cloud) <= count:
        return cloud
    return cloud[np.linspace(0, len(cloud) - 1, count).astype(np.int64)]


def _starts(cloud: NDArray[np.float64], count: int) -> list[float]:
    """The turns to start from: the seen points' long axis both ways, then evenly spread."""
    xy = cloud[:, :2] - cloud[:, :2].mean(axis=0)
    values, vectors = np.linalg.eigh(xy.T @ xy)
    long_axis = vectors[:, int(np.argmax(values))]
    along = math.atan2(float(long_axis[1]), float(long_axis[0]))
    spread = [2.0 * math.pi * k / count for k in range(count)]
    return [along, along + math.pi, *spread]


def _refine(
    cloud: NDArray[np.float64],
    model: NDArray[np.float64],
    tree: cKDTree,
    top: NDArray[np.float64],
    start: tuple[float, NDArray[np.float64] | None],
    cfg: RegistrationConfig,
    keep_share: float = 1.0,
) -> ModelFit:
    """Closest-point iterations from ``start``, a turn and a shift (trimmed to ``keep_share``).

    The default shift puts the model's top at the seen top, their middles above each other.
    """
    yaw, shift = start
    if shift is None:
        turned = model @ _turn(yaw).T
        shift = np.array([*(cloud[:, :2].mean(axis=0) - turned[:, :2].mean(axis=0)),
                          cloud[:, 2].max() - turned[:, 2].max()])  # fmt: skip
    for _ in range(cfg.iterations):
        local = (cloud - shift) @ _turn(yaw)
        distances, index = tree.query(local)
        chosen = _nearest(distances, keep_share)
        new_yaw, new_shift = _align(model[index[chosen]], cloud[chosen])
        moved = float(np.linalg.norm(new_shift - shift)) + abs(
            math.remainder(new_yaw - yaw, math.tau)
        )
        yaw, shift = new_yaw, new_shift
        if moved < cfg.tolerance_m:
            break
    return _scored(cloud, tree, top, yaw, shift, cfg, keep_share)


def _nearest(distances: NDArray[np.float64], keep_share: float) -> NDArray[np.int64]:
    """The indices of the ``keep_share`` of ``distances`` that are smallest (all when 1)."""
    if keep_share >= 1.0:
        return np.arange(len(distances))
    count = max(3, round(keep_share * len(distances)))
    return np.argsort(distances, kind="stable")[:count]


def _align(
    model: NDArray[np.float64], cloud: NDArray[np.float64]
) -> tuple[float, NDArray[np.float64]]:
    """The turn about z and the shift that best put ``model`` points on their ``cloud`` partners."""
    model_mean, cloud_mean = model.mean(axis=0), cloud.mean(axis=0)
    a, b = model[:, :2] - model_mean[:2], cloud[:, :2] - cloud_mean[:2]
    yaw = math.atan2(float(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])),
                     float(np.sum(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1])))  # fmt: skip
    return yaw, cloud_mean - _turn(yaw) @ model_mean


def _scored(
    cloud: NDArray[np.float64],
    tree: cKDTree,
    top: NDArray[np.float64],
    yaw: float,
    shift: NDArray[np.float64],
    cfg: RegistrationConfig,
    keep_share: float = 1.0,
) -> ModelFit:
    """The fit at (``yaw``, ``shift``) with its residuals (of the ``keep_share`` nearest)."""
    distances, _ = tree.query((cloud - shift) @ _turn(yaw))
    distances = distances[_nearest(distances, keep_share)]
    placed_top = top @ _turn(yaw).T + shift
    near, _ = cKDTree(cloud[:, :2]).query(placed_top[:, :2])
    return ModelFit(
        position_m=shift,
        yaw_rad=math.remainder(yaw, math.tau),
        rms_m=float(np.sqrt(np.mean(distances**2))),
        inlier_share=float(np.mean(distances <= cfg.inlier_m)),
        top_unseen_share=float(np.mean(near > 2.0 * cfg.inlier_m)),
    )


def _best(fits: Sequence[ModelFit], prior_yaw: float | None, cfg: RegistrationConfig) -> ModelFit:
    """The fit with the lowest score; among alike ones the turn nearest the prior."""

    def score(fit: ModelFit) -> float:
        clipped = min(fit.rms_m, 2.0 * cfg.inlier_m)
        return clipped + cfg.inlier_m * ((1.0 - fit.inlier_share) + fit.top_unseen_share)

    lowest = min(score(fit) for fit in fits)
    alike = [fit for fit in fits if score(fit) <= lowest + cfg.tie_m]
    if prior_yaw is None:
        return min(alike, key=score)
    return min(alike, key=lambda fit: abs(math.remainder(fit.yaw_rad - prior_yaw, math.tau)))


def _turn(yaw: float) -> NDArray[np.float64]:
    """The (3, 3) rotation by ``yaw`` about z."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _top(model: NDArray[np.float64]) -> NDArray[np.float64]:
    """The model's highest point in each :data:`TOP_CELL_M` cell of the horizontal plane."""
    cells = np.floor(model[:, :2] / TOP_CELL_M).astype(np.int64)
    order = np.lexsort((-model[:, 2], cells[:, 1], cells[:, 0]))
    ordered = cells[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = np.any(ordered[1:] != ordered[:-1], axis=1)
    return model[order[first]]


def _surface(part: Part, spacing_m: float) -> NDArray[np.float64]:
    """Points on one part's surface in the part's own frame (m)."""
    if isinstance(part, Box):
        return _box_surface(np.asarray(part.half_extents), spacing_m)
    if isinstance(part, Cylinder):
        return _cylinder_surface(part.radius, part.length, spacing_m)
    if isinstance(part, Sphere):
        return _sphere_surface(part.radius, spacing_m)
    raise PerceptionError(f"model_points: unknown part {part!r}")


def _grid(low: float, high: float, spacing_m: float) -> NDArray[np.float64]:
    """Evenly spaced values from ``low`` to ``high``, at least two, ends included."""
    return np.linspace(low, high, max(2, math.ceil((high - low) / spacing_m) + 1))


def _box_surface(half: NDArray[np.float64], spacing_m: float) -> NDArray[np.float64]:
    """The six faces of a box of half extents ``half``."""
    faces = []
    for axis in range(3):
        u, v = (axis + 1) % 3, (axis + 2) % 3
        a, b = np.meshgrid(_grid(-half[u], half[u], spacing_m), _grid(-half[v], half[v], spacing_m))
        for sign in (-1.0, 1.0):
            face = np.zeros((a.size, 3))
            face[:, u], face[:, v], face[:, axis] = a.ravel(), b.ravel(), sign * half[axis]
            faces.append(face)
    return np.concatenate(faces)


def _cylinder_surface(radius: float, length: float, spacing_m: float) -> NDArray[np.float64]:
    """The side and both caps of a cylinder along z."""
    turns = np.linspace(0.0, math.tau, max(8, int(math.tau * radius / spacing_m)), endpoint=False)
    heights = _grid(-length / 2.0, length / 2.0, spacing_m)
    t, h = np.meshgrid(turns, heights)
    side = np.stack([radius * np.cos(t.ravel()), radius * np.sin(t.ravel()), h.ravel()], axis=1)
    caps = []
    for ring in _grid(0.0, radius, spacing_m):
        count = max(1, int(math.tau * ring / spacing_m))
        angle = np.linspace(0.0, math.tau, count, endpoint=False)
        for z in (-length / 2.0, length / 2.0):
            caps.append(
                np.stack([ring * np.cos(angle), ring * np.sin(angle), np.full(count, z)], 1)
            )
    return np.concatenate([side, *caps])


def _sphere_surface(radius: float, spacing_m: float) -> NDArray[np.float64]:
    """Points spread over a sphere (a Fibonacci lattice)."""
    count = max(12, int(4.0 * math.pi * radius**2 / spacing_m**2))
    k = np.arange(count) + 0.5
    polar = np.arccos(1.0 - 2.0 * k / count)
    azimuth = math.pi * (1.0 + math.sqrt(5.0)) * k
    return radius * np.stack(
        [np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth), np.cos(polar)], axis=1
    )
