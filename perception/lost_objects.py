"""Objects lost between two looks, found again: split from a neighbour's cluster, or farther away.

The binding of a later frame looks for each object within 8 cm of where it was last seen
(:func:`~toolsmith.perception.segmentation.bind_clusters`). Two things make it lose an object
that is still on the table, both after an attempt pushed it:

- it was pushed against another object, their points form one cluster, and that cluster is
  bound to the other name (whose centroid moves by centimetres); the pushed object is left
  unbound although its points are in view;
- it was pushed farther than the gate, and its cluster is left over, bound to no name.

:func:`find_lost` looks for each object the frame left unbound but an earlier look saw, in
that order. First in the bound clusters, by the objects' models when the robot knows them
(:class:`KnownModels`), in a neighbour's cluster that grew by at least :data:`MIN_SHARE` of the
lost object's last point count: the neighbour's model is registered to its cluster (trimmed to the
points nearest it, as many as the lost object leaves, so the lost object's do not drag it), the
points farther than :data:`SPLIT_M` from it are the lost object's first guess, and then both
models are fitted to their points and each point goes to the nearer, a few times over. When
the lost object's share is about as many points as it showed last time, of about its size,
within :data:`FAR_GATE_M` of where it was, and both models fit at least :data:`MODEL_SHARE` of
their points, it is split off and bound to the lost object. This holds when the neighbour
moved too. Without the models, or where they find nothing, by the
last views: the points of a cluster farther than :data:`SPLIT_M` from every point of its own
object's last view are new to it, and split off on the same checks (without the models). Then
in the leftover clusters within :data:`FAR_GATE_M` of where it was last seen, outside the props'
places, of about its last size (each extent within :data:`SIZE_TOLERANCE` of it or 15 mm); the
nearest is bound. The lost objects are served largest first, each takes the first match, and
a leftover is taken once.

Known limits (a review found them; not yet handled): the split by last views does not check
that the neighbour's cluster grew, so a neighbour that slid or turned can lose its leading band
or corners to a lost object of that size; once a merged cluster has been bound to the
neighbour, its view holds the lost object's points, the cluster no longer grows, and neither
split looks there again (the grow check keeps the split by models, a few registrations per
neighbour, off every later frame's neighbours); a model fitted to a merged cluster can settle
on the lost object's points instead of its own when the two are alike in size; an object the
registration cannot fit upright (tipped, or lying on another) is not split; two lost objects
merged into one neighbour are not told apart; a leftover may be an undeclared object or a
fragment, and the object found in it keeps its spectrum and material; an object the recovery
has just moved is looked for from where it was before the move; a refound binding's
``distance_m`` is from the last view and its cluster's label is -1.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.point_cloud import as_points
from toolsmith.perception.registration import ModelFit, fit_model
from toolsmith.perception.scene_object import SceneObject
from toolsmith.perception.segmentation import (
    Binding,
    ObjectCluster,
    SceneSegmentation,
    size_of,
)

SPLIT_M = 0.006
"""A point of a grown cluster this far from its object's last view is new to that object (m)."""

MIN_SHARE = 0.3
"""The split-off or far points must be at least this share of the lost object's last view."""

MAX_SHARE = 1.8
"""... and at most this share (more: they are not the lost object alone)."""

MIN_POINTS = 20
"""The fewest points an object is found again with."""

FAR_GATE_M = 0.25
"""How far from where it was last seen a leftover cluster may lie to be the lost object (m)."""

SIZE_TOLERANCE = 0.35
"""A found-again object's extents may differ from its last view's by this share (or 15 mm)."""

SIZE_SLACK_M = 0.015
"""... or by this much, whichever is more (a small object's extents vary by the noise)."""

MODEL_SHARE = 0.5
"""Both models must fit at least this share of their points for a split by models (the share
the executive acts on, ``executive.estimates.MIN_INLIER_SHARE``)."""


MIN_KEEP_SHARE = 0.3
"""The neighbour's first, trimmed fit aligns at least this share of its cluster's points."""

SPLIT_ROUNDS = 3
"""How many times the split by models refits both models and shares the points anew."""


@dataclass(frozen=True)
class KnownModels:
    """The objects' models the robot knows, for the split by models.

    Attributes:
        points: Object name -> (M, 3) float64 points on its model's surface, object frame, m
            (:func:`~toolsmith.perception.registration.object_model`).
        yaws: Object name -> the turn it was last fitted at (rad): the fits' prior.
    """

    points: Mapping[str, NDArray[np.float64]] = field(default_factory=lambda: MappingProxyType({}))
    yaws: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))

    def __post_init__(self) -> None:
        """Check the models' shapes and the turns; store read-only copies.

        Raises:
            PerceptionError: A model that is not (M, 3) finite with M >= 3, or a non-finite turn.
        """
        points = {name: as_points(model, f"KnownModels.points[{name!r}]", min_count=3)
                  for name, model in self.points.items()}  # fmt: skip
        yaws = {name: float(yaw) for name, yaw in self.yaws.items()}
        bad = [name for name, yaw in yaws.items() if not math.isfinite(yaw)]
        if bad:
            raise PerceptionError(f"KnownModels.yaws: non-finite turns for {bad}")
        object.__setattr__(self, "points", MappingProxyType(points))
        object.__setattr__(self, "yaws", MappingProxyType(yaws))


@dataclass(frozen=True)
class Refound:
    """How a lost object was found again.

    Attributes:
        name: The object's name.
        how: ``split by model`` or ``split`` (from another object's cluster, by the models or
            by the last views) or ``far`` (a leftover cluster).
        source: The name whose cluster it was split from, or None for a leftover.
        moved_m: How far its points' centroid lies from its last view's (horizontal, m).
    """

    name: str
    how: str
    source: str | None
    moved_m: float


def find_lost(
    segmentation: SceneSegmentation,
    last: Mapping[str, SceneObject],
    keep_out: Sequence[tuple[float, float, float]] = (),
    models: KnownModels | None = None,
) -> tuple[SceneSegmentation, tuple[Refound, ...]]:
    """Return ``segmentation`` with the lost objects found again, and how each was found.

    Args:
        segmentation: A later frame's binding.
        last: The objects as last seen (their earlier views), by name.
        keep_out: Places no leftover cluster is taken from: (x, y, radius), m (the props').
        models: The objects' models, for the split by models; None splits by last views only.

    Returns:
        The binding with the objects found again (bound, no longer unmatched; a leftover
        taken is no longer a leftover), and a :class:`Refound` for each.
    """
    bindings = dict(segmentation.bindings)
    leftovers = list(segmentation.unmatched_clusters)
    found: list[Refound] = []
    known = models or KnownModels()
    lost = [n for n in segmentation.unmatched_objects if n in last]
    lost.sort(key=lambda n: -len(last[n].points_world))
    for name in lost:
        view = last[name]
        hit = (
            _split_by_model(name, view, bindings, last, known)
            or _split(name, view, bindings, last)
            or _far(name, view, bindings, leftovers, keep_out)
        )
        if hit is not None:
            found.append(hit)
    unmatched = tuple(n for n in segmentation.unmatched_objects if n not in bindings)
    result = SceneSegmentation(
        MappingProxyType(bindings), unmatched, tuple(leftovers), segmentation.cloud
    )
    return result, tuple(found)


def _split(
    name: str,
    view: SceneObject,
    bindings: dict[str, Binding],
    last: Mapping[str, SceneObject],
) -> Refound | None:
    """Split the lost object's points off a grown neighbour's cluster, if one holds them."""
    for other, binding in list(bindings.items()):
        before = last.get(other)
        points = binding.cluster.points
        if before is None:
            continue
        distances, _ = cKDTree(before.points_world).query(points)
        new = distances > SPLIT_M
        if np.count_nonzero(~new) < MIN_POINTS or not _looks_like(points[new], view):
            continue
        if np.linalg.norm(points[new, :2].mean(axis=0) - view.centroid[:2]) > FAR_GATE_M:
            continue
        bindings[other] = _binding(other, points[~new], binding.fragments, before)
        bindings[name] = _binding(name, points[new], 0, view)
        return Refound(name, "split", other, bindings[name].distance_m)
    return None


def _split_by_model(
    name: str,
    view: SceneObject,
    bindings: dict[str, Binding],
    last: Mapping[str, SceneObject],
    known: KnownModels,
) -> Refound | None:
    """Split a neighbour's cluster between its model and the lost object's, if that fits.

    The lost object's part must be about its size, near where it was, and fitted by its model.
    """
    own = known.points.get(name)
    if own is None:
        return None
    for other, binding in list(bindings.items()):
        model, before = known.points.get(other), last.get(other)
        points = binding.cluster.points
        if model is None or before is None or len(points) < 2 * MIN_POINTS:
            continue
        if len(points) < len(before.points_world) + MIN_SHARE * len(view.points_world):
            continue  # it did not grow by the lost object's points
        if np.linalg.norm(points[:, :2] - view.centroid[:2], axis=1).min() > FAR_GATE_M:
            continue
        pair = (model, own)
        priors = (known.yaws.get(other), known.yaws.get(name))
        neighbours, fits = _shared(points, pair, priors, len(view.points_world))
        lost = points[~neighbours]
        if np.count_nonzero(neighbours) < MIN_POINTS or not _looks_like(lost, view):
            continue
        if np.linalg.norm(lost[:, :2].mean(axis=0) - view.centroid[:2]) > FAR_GATE_M:
            continue
        if min(fit.inlier_share for fit in fits) < MODEL_SHARE:
            continue
        bindings[other] = _binding(other, points[neighbours], binding.fragments, before)
        bindings[name] = _binding(name, lost, 0, view)
        return Refound(name, "split by model", other, bindings[name].distance_m)
    return None


def _shared(
    points: NDArray[np.float64],
    models: tuple[NDArray[np.float64], NDArray[np.float64]],
    priors: tuple[float | None, float | None],
    lost: int,
) -> tuple[NDArray[np.bool_], tuple[ModelFit, ModelFit]]:
    """Share ``points`` between the neighbour's model and the lost object's.

    The neighbour's model is fitted first, trimmed to the share of the points the lost object
    (``lost`` points last time) leaves it (at least :data:`MIN_KEEP_SHARE`), so the lost
    object's points do not drag it; then, :data:`SPLIT_ROUNDS` times, each model is fitted to
    its points and every point goes to the nearer fitted model.

    Returns:
        Which points are the neighbour's, and the two last fits (neighbour's, lost object's).
    """
    keep = min(1.0, max(MIN_KEEP_SHARE, 1.0 - lost / len(points)))
    fit = fit_model(points, models[0], priors[0], keep_share=keep)
    neighbours = _distances(points, models[0], fit) <= SPLIT_M
    fits = (fit, fit)
    for _ in range(SPLIT_ROUNDS):
        if min(np.count_nonzero(neighbours), np.count_nonzero(~neighbours)) < 3:
            break
        fits = (fit_model(points[neighbours], models[0], priors[0]),
                fit_model(points[~neighbours], models[1], priors[1]))  # fmt: skip
        near = [_distances(points, model, f) for model, f in zip(models, fits, strict=True)]
        neighbours = near[0] <= near[1]
    return neighbours, fits


def _distances(
    points: NDArray[np.float64], model: NDArray[np.float64], fit: ModelFit
) -> NDArray[np.float64]:
    """How far each of ``points`` lies from ``model`` placed by ``fit`` (m)."""
    local = (points - fit.position_m) @ fit.rotation
    distances, _ = cKDTree(model).query(local)
    return np.asarray(distances, dtype=np.float64)


def _far(
    name: str,
    view: SceneObject,
    bindings: dict[str, Binding],
    leftovers: list[ObjectCluster],
    keep_out: Sequence[tuple[float, float, float]],
) -> Refound | None:
    """Take the nearest leftover cluster of the lost object's size within the far gate."""
    best: tuple[float, int] | None = None
    for index, cluster in enumerate(leftovers):
        centre = cluster.centroid[:2]
        if any(np.hypot(centre[0] - x, centre[1] - y) <= r for x, y, r in keep_out):
            continue
        distance = float(np.linalg.norm(centre - view.centroid[:2]))
        nearer = best is None or distance < best[0]
        if distance <= FAR_GATE_M and nearer and _looks_like(cluster.points, view):
            best = (distance, index)
    if best is None:
        return None
    cluster = leftovers.pop(best[1])
    bindings[name] = Binding(name, cluster, best[0])
    return Refound(name, "far", None, best[0])


def _looks_like(points: NDArray[np.float64], view: SceneObject) -> bool:
    """Whether ``points`` are about as many as ``view`` showed, and of about its size."""
    count, seen = len(points), len(view.points_world)
    if count < max(MIN_POINTS, MIN_SHARE * seen) or count > MAX_SHARE * seen:
        return False
    now, then = np.asarray(size_of(points)), np.asarray(size_of(view.points_world))
    return bool(np.all(np.abs(now - then) <= np.maximum(SIZE_TOLERANCE * then, SIZE_SLACK_M)))


def _binding(name: str, points: NDArray[np.float64], fragments: int, view: SceneObject) -> Binding:
    """A binding of ``points`` to ``name``, its distance from the object's last view."""
    cluster = ObjectCluster(-1, points)
    gap = float(np.linalg.norm(cluster.centroid[:2] - view.centroid[:2]))
    return Binding(name, cluster, gap, fragments)
