"""Objects lost between two looks, found again: split from a neighbour's cluster, or farther away.

The binding of a later frame looks for each object within 8 cm of where it was last seen
(:func:`~toolsmith.perception.segmentation.bind_clusters`). Two things make it lose an object
that is still on the table, both after an attempt pushed it:

- it was pushed against another object, their points form one cluster, and that cluster is
  bound to the other name (whose centroid moves by centimetres); the pushed object is left
  unbound although its points are in view;
- it was pushed farther than the gate, and its cluster is left over, bound to no name.

:func:`find_lost` looks for each object the frame left unbound but an earlier look saw, in
that order. First in the bound clusters: the points of a cluster farther than :data:`SPLIT_M`
from every point of its own object's last view are new to it; when they are about as many as
the lost object showed last time, of about its size and within :data:`FAR_GATE_M` of where it
was, they are split off and bound to the lost object, and the neighbour keeps the rest. Then in
the leftover clusters within :data:`FAR_GATE_M` of where it was last seen, outside the props'
places, of about its last size (each extent within :data:`SIZE_TOLERANCE` of it or 15 mm); the
nearest is bound. The lost objects are served largest first, each takes the first match, and
a leftover is taken once.

Known limits (a review found them; not yet handled): the split does not check that the
neighbour's cluster grew, so a neighbour that slid or turned can lose its leading band or
corners to a lost object of that size; once a merged cluster has been bound to the neighbour,
its view holds the lost object's points and the split cannot find them again; two lost objects
merged into one neighbour are not told apart; a leftover may be an undeclared object or a
fragment, and the object found in it keeps its spectrum and material; an object the recovery
has just moved is looked for from where it was before the move; a refound binding's
``distance_m`` is from the last view and its cluster's label is -1.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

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


@dataclass(frozen=True)
class Refound:
    """How a lost object was found again.

    Attributes:
        name: The object's name.
        how: ``split`` (from another object's cluster) or ``far`` (a leftover cluster).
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
) -> tuple[SceneSegmentation, tuple[Refound, ...]]:
    """Return ``segmentation`` with the lost objects found again, and how each was found.

    Args:
        segmentation: A later frame's binding.
        last: The objects as last seen (their earlier views), by name.
        keep_out: Places no leftover cluster is taken from: (x, y, radius), m (the props').

    Returns:
        The binding with the objects found again (bound, no longer unmatched; a leftover
        taken is no longer a leftover), and a :class:`Refound` for each.
    """
    bindings = dict(segmentation.bindings)
    leftovers = list(segmentation.unmatched_clusters)
    found: list[Refound] = []
    lost = [n for n in segmentation.unmatched_objects if n in last]
    lost.sort(key=lambda n: -len(last[n].points_world))
    for name in lost:
        view = last[name]
        hit = _split(name, view, bindings, last) or _far(name, view, bindings, leftovers, keep_out)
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
