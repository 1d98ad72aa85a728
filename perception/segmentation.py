"""Object points to named objects: DBSCAN clusters bound to the scenario's declared objects.

The robot is told which objects are on the table and roughly where (the scenario's names and
poses); perception finds what is really there and ties the two together:

1. :func:`cluster_points` splits the object cloud of :mod:`perception.point_cloud` with open3d's
   DBSCAN and drops clusters too small to be an object (specks of depth noise, slivers of a
   rim seen edge-on).
2. :func:`bind_clusters` assigns clusters to declared names by Hungarian matching
   (``scipy.optimize.linear_sum_assignment``) of the horizontal distance between each cluster's
   centroid and each declared position, with a gate: a pair farther apart than ``gate_m`` is
   never matched. Horizontal, because a declared pose's height is the table top or a centre of
   mass, while a partial view's centroid is on the visible surface. A declared object may
   also say how big it looked (``size_m``, the sorted extents of an earlier view: the
   executive binds every later frame to the last one); the cost then adds ``size_weight``
   times the difference in size, so that two objects that came to lie near each other's old
   places are told apart by their size, not swapped. A cluster the matching left
   over is a fragment of a bound object (a bowl seen as the outside of its near wall and,
   over a rim that dropped out, its inside several centimetres further down) when its
   centroid is nearest to that object's declared position, its points come within
   ``merge_gap_m`` of the bound cluster's in plan view (fragments of one object stack over
   its footprint; different objects stand apart on the table), and the two together are
   still centred within the gate; it is then merged in. The fragment's own centroid may lie
   past the gate (a bowl's near wall is a radius from its centre), and the matching may have
   picked the fragment and left the bulk over: both ways merge. A large neighbour (a prop
   beside an object) would pull the joint centroid out of the gate and stays apart. (A
   leftover cluster is never within the gate of an unbound declared object: the optimal
   assignment would have paired them.)
3. What stays unmatched is reported, not hidden: declared objects without a cluster (occluded,
   too small or not where they were said to be) and clusters without a name (props, the robot,
   objects nobody declared).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.point_cloud import (
    CloudConfig,
    ObjectCloud,
    as_points,
    extract_object_points,
    to_open3d,
)
from toolsmith.perception.scene_object import SceneObject
from toolsmith.worlds.camera import CameraFrame
from toolsmith.worlds.scenario import Scenario


@dataclass(frozen=True)
class SegmentationConfig:
    """Parameters of clustering and binding.

    Attributes:
        eps_m: DBSCAN neighbourhood radius (m). Five voxels of the default 3 mm grid: it bridges
            the gaps that grazing-angle dropouts cut into one object (about 12 mm on a cup's
            rim) and stays well under the 5 cm or more between the scenarios' objects.
        min_points: DBSCAN core-point count: a point with this many neighbours within ``eps_m``
            (itself included) grows a cluster; fewer make it border or noise.
        min_cluster_points: Clusters with fewer points are dropped (a 2.5 cm coin seen from the
            tabletop camera has about 80).
        gate_m: The largest horizontal distance (m) between a cluster's centroid and a declared
            position that may be matched.
        merge_gap_m: A leftover cluster whose points come this close (m, horizontally) to the
            bound cluster of the nearest declared object is merged into it. Over the near rim
            of a 19 cm bowl the camera sees the inside again about 3 cm further back.
        size_weight: Metres of position difference one metre of size difference costs, for a
            declared object that gives its ``size_m`` (the L1 distance of the sorted extents).
    """

    eps_m: float = 0.015
    min_points: int = 6
    min_cluster_points: int = 20
    gate_m: float = 0.08
    merge_gap_m: float = 0.05
    size_weight: float = 1.0

    def __post_init__(self) -> None:
        """Check every field is positive.

        Raises:
            PerceptionError: Naming the bad field.
        """
        for name in ("eps_m", "gate_m", "merge_gap_m", "size_weight"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise PerceptionError(f"SegmentationConfig: {name}: expected > 0, got {value!r}")
        for name in ("min_points", "min_cluster_points"):
            if getattr(self, name) < 1:
                raise PerceptionError(
                    f"SegmentationConfig: {name}: expected >= 1, got {getattr(self, name)}"
                )


@dataclass(frozen=True, eq=False)
class ObjectCluster:
    """One cluster of object points.

    Attributes:
        label: The cluster's index, in order of decreasing size.
        points: (N, 3) float64 points, world frame, m; read-only.
    """

    label: int
    points: NDArray[np.float64]

    def __post_init__(self) -> None:
        """Store a checked read-only copy of the points.

        Raises:
            PointCloudError: The points are not (N, 3), finite, N >= 1.
        """
        object.__setattr__(self, "points", as_points(self.points, "ObjectCluster.points", 1))

    @property
    def centroid(self) -> NDArray[np.float64]:
        """(3,) float64 mean of the points, world frame, m."""
        return np.asarray(self.points.mean(axis=0), dtype=np.float64)


@dataclass(frozen=True)
class DeclaredObject:
    """An object the robot is told about: its name and nominal position (a prior).

    Attributes:
        name: The object's name (its planning symbol's object).
        position_m: Nominal (x, y, z), world frame, m; binding uses only x and y.
        size_m: How big it looked when last seen: its extents sorted from the largest (m), or
            None when it has not been seen (:func:`size_of`).
    """

    name: str
    position_m: tuple[float, float, float]
    size_m: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        """Check the name, the position and the size.

        Raises:
            PerceptionError: An empty name, a position that is not 3 finite numbers, or a size
                that is not 3 finite numbers >= 0.
        """
        if self.size_m is not None:
            size = tuple(float(v) for v in self.size_m)
            if len(size) != 3 or not all(math.isfinite(v) and v >= 0 for v in size):
                raise PerceptionError(
                    f"DeclaredObject {self.name!r}: size_m: expected 3 finite numbers >= 0, "
                    f"got {self.size_m!r}"
                )
            object.__setattr__(self, "size_m", size)
        if not isinstance(self.name, str) or not self.name:
            raise PerceptionError(
                f"DeclaredObject: name: expected a non-empty str, got {self.name!r}"
            )
        position = tuple(float(v) for v in self.position_m)
        if len(position) != 3 or not all(math.isfinite(v) for v in position):
            raise PerceptionError(
                f"DeclaredObject {self.name!r}: position_m: expected 3 finite numbers, "
                f"got {self.position_m!r}"
            )
        object.__setattr__(self, "position_m", position)


def declared_objects(scenario: Scenario) -> tuple[DeclaredObject, ...]:
    """Return a scenario's objects as declared: names and nominal positions, in file order."""
    return tuple(DeclaredObject(o.name, o.pose.position) for o in scenario.objects)


def size_of(points: NDArray[np.float64]) -> tuple[float, float, float]:
    """Return a cluster's size: its extents along its principal axes, largest first (m).

    Args:
        points: (N, 3) float64 points, world frame, m.
    """
    extents = np.sort(SceneObject.from_points("cluster", points).extents_m)[::-1]
    return (float(extents[0]), float(extents[1]), float(extents[2]))


def seen_again(objects: Sequence[SceneObject], declared: Sequence[DeclaredObject]
               ) -> tuple[DeclaredObject, ...]:  # fmt: skip
    """Return the declared objects with the last perceived position and size as their prior.

    An object that was not perceived keeps its declared prior.

    Args:
        objects: The objects perceived in the last frame.
        declared: What the robot was told, in declaration order.
    """
    seen = {o.name: o for o in objects}
    out = []
    for d in declared:
        obj = seen.get(d.name)
        if obj is None:
            out.append(d)
            continue
        x, y, z = (float(v) for v in obj.centroid)
        out.append(DeclaredObject(d.name, (x, y, z), size_of(obj.points_world)))
    return tuple(out)


@dataclass(frozen=True, eq=False)
class Binding:
    """A declared object and the cluster bound to it.

    Attributes:
        name: The declared object's name.
        cluster: Its points (with any merged fragments).
        distance_m: Horizontal distance from the declared position to the cluster's centroid.
        fragments: How many leftover clusters were merged into the matched one.
    """

    name: str
    cluster: ObjectCluster
    distance_m: float
    fragments: int = 0


@dataclass(frozen=True, eq=False)
class SceneSegmentation:
    """Clusters bound to declared objects, and what was left over on either side.

    Attributes:
        bindings: Declared name -> its binding, in declaration order; only bound names.
        unmatched_objects: Declared names no cluster was bound to, in declaration order.
        unmatched_clusters: Clusters bound to no name, largest first.
        cloud: The object cloud the clusters came from (None when clusters were given).
    """

    bindings: Mapping[str, Binding]
    unmatched_objects: tuple[str, ...]
    unmatched_clusters: tuple[ObjectCluster, ...]
    cloud: ObjectCloud | None = None

    def scene_objects(self) -> tuple[SceneObject, ...]:
        """Return a :class:`SceneObject` per bound name (no spectrum or material yet)."""
        return tuple(
            SceneObject.from_points(name, binding.cluster.points)
            for name, binding in self.bindings.items()
        )

    def report(self) -> str:
        """Return a few lines for people: what was bound, and what was not."""
        lines = [
            f"bound {len(self.bindings)} of {len(self.bindings) + len(self.unmatched_objects)} "
            f"declared objects"
        ]
        for name, b in self.bindings.items():
            extra = f", {b.fragments} fragment(s) merged" if b.fragments else ""
            lines.append(
                f"  {name}: {len(b.cluster.points)} points, {b.distance_m * 100:.1f} cm from "
                f"its declared position{extra}"
            )
        if self.unmatched_objects:
            lines.append(
                "not found (occluded, too small, or moved): " + ", ".join(self.unmatched_objects)
            )
        for c in self.unmatched_clusters:
            x, y, z = c.centroid
            lines.append(
                f"unnamed cluster of {len(c.points)} points at ({x:.3f}, {y:.3f}, {z:.3f}) m"
            )
        return "\n".join(lines)


def cluster_points(
    points: NDArray[np.float64], config: SegmentationConfig | None = None
) -> tuple[ObjectCluster, ...]:
    """Split object points into clusters with open3d's DBSCAN; drop the tiny ones.

    Args:
        points: (N, 3) float64 object points (table removed), world frame, m.
        config: DBSCAN radius and counts; default :class:`SegmentationConfig`.

    Returns:
        The clusters with at least ``min_cluster_points`` points, largest first (ties in
        order of their first point), labelled 0, 1, ... in that order.

    Raises:
        PointCloudError: The points are not (N, 3) and finite.
    """
    config = config or SegmentationConfig()
    cloud = as_points(points, "cluster_points: points")
    if len(cloud) == 0:
        return ()
    labels = np.asarray(to_open3d(cloud).cluster_dbscan(config.eps_m, config.min_points))
    groups = [np.flatnonzero(labels == label) for label in range(int(labels.max()) + 1)]
    kept = [g for g in groups if len(g) >= config.min_cluster_points]
    kept.sort(key=lambda g: (-len(g), int(g[0])))
    return tuple(ObjectCluster(i, cloud[g]) for i, g in enumerate(kept))


def _xy_distances(
    clusters: Sequence[ObjectCluster], declared: Sequence[DeclaredObject]
) -> NDArray[np.float64]:
    """Return the (C, D) horizontal distances (m) from cluster centroids to declared positions."""
    centroids = np.array([c.centroid[:2] for c in clusters]).reshape(-1, 2)
    positions = np.array([d.position_m[:2] for d in declared]).reshape(-1, 2)
    return np.asarray(
        np.linalg.norm(centroids[:, None, :] - positions[None, :, :], axis=-1), dtype=np.float64
    )


def _horizontal_gap_m(a: ObjectCluster, b: ObjectCluster) -> float:
    """Return the smallest horizontal distance (m) between a point of ``a`` and one of ``b``."""
    distances, _ = cKDTree(b.points[:, :2]).query(a.points[:, :2])
    return float(np.min(distances))


def _is_fragment(
    piece: ObjectCluster,
    body: ObjectCluster,
    declared: DeclaredObject,
    config: SegmentationConfig,
) -> bool:
    """Return whether a leftover cluster is a piece of a bound one.

    It must come within ``merge_gap_m`` of the body in plan view, and the two together must
    still be centred within the gate of the declared position; the piece's own centroid may
    be past the gate (a bowl's near wall lies a radius from the bowl's centre).
    """
    if _horizontal_gap_m(piece, body) > config.merge_gap_m:
        return False
    merged = np.concatenate([body.points, piece.points]).mean(axis=0)
    return bool(np.hypot(*(merged[:2] - np.asarray(declared.position_m[:2]))) <= config.gate_m)


def _merged(clusters: Sequence[ObjectCluster], indices: Sequence[int]) -> ObjectCluster:
    """Return the clusters at ``indices`` as one, labelled as the first."""
    if len(indices) == 1:
        return clusters[indices[0]]
    points = np.concatenate([clusters[i].points for i in indices])
    return ObjectCluster(clusters[indices[0]].label, points)


def _size_costs(
    clusters: Sequence[ObjectCluster], declared: Sequence[DeclaredObject], weight: float
) -> NDArray[np.float64]:
    """Return the (C, D) size terms of the matching cost (0 for an object never seen)."""
    costs = np.zeros((len(clusters), len(declared)), dtype=np.float64)
    sized = [d for d, obj in enumerate(declared) if obj.size_m is not None]
    if not sized:
        return costs
    sizes = np.array([size_of(c.points) for c in clusters]).reshape(-1, 3)
    for d in sized:
        size = declared[d].size_m
        assert size is not None
        costs[:, d] = weight * np.abs(sizes - np.asarray(size)).sum(axis=1)
    return costs


def _match(
    distances: NDArray[np.float64], gate_m: float, extra: NDArray[np.float64] | None = None
) -> dict[int, list[int]]:
    """Return declared index -> [cluster index] of the gated minimum-cost assignment.

    The cost is the distance plus ``extra`` (the size terms); the gate is on the distance.
    """
    if distances.size == 0:
        return {}
    # A gated pair gets a cost no accepted pair can reach, so it is chosen only when nothing else
    # is left, and is then rejected below; the gate never changes which allowed pairs win.
    allowed = distances <= gate_m
    total = distances if extra is None else distances + extra
    cost = np.where(allowed, total, gate_m * 1e3 + float(total.max(initial=0.0)))
    rows, cols = linear_sum_assignment(cost)
    return {int(d): [int(c)] for c, d in zip(rows, cols, strict=True) if allowed[c, d]}


def _check_declared(declared: Sequence[DeclaredObject]) -> None:
    """Reject duplicate declared names."""
    names = [d.name for d in declared]
    for i, name in enumerate(names):
        if name in names[:i]:
            raise PerceptionError(f"bind_clusters: declared[{i}]: duplicate name {name!r}")


def bind_clusters(
    clusters: Sequence[ObjectCluster],
    declared: Sequence[DeclaredObject],
    config: SegmentationConfig | None = None,
) -> SceneSegmentation:
    """Bind clusters to declared objects: gated Hungarian matching, then fragment merging.

    Args:
        clusters: The clusters (e.g. from :func:`cluster_points`).
        declared: The declared objects, names distinct.
        config: ``gate_m`` and ``merge_gap_m``; default :class:`SegmentationConfig`.

    Returns:
        The bindings and what stayed unmatched (``cloud`` is None).

    Raises:
        PerceptionError: Two declared objects share a name.
    """
    config = config or SegmentationConfig()
    _check_declared(declared)
    distances = _xy_distances(clusters, declared)
    members = _match(distances, config.gate_m, _size_costs(clusters, declared, config.size_weight))
    leftovers = [c for c in range(len(clusters)) if all(c not in m for m in members.values())]
    for c in list(leftovers):
        nearest = int(np.argmin(distances[c])) if len(declared) else -1
        if nearest in members and _is_fragment(
            clusters[c], _merged(clusters, members[nearest]), declared[nearest], config
        ):
            members[nearest].append(c)
            leftovers.remove(c)
    bindings: dict[str, Binding] = {}
    for d, obj in enumerate(declared):
        if d in members:
            merged = _merged(clusters, members[d])
            gap = float(np.linalg.norm(merged.centroid[:2] - np.asarray(obj.position_m[:2])))
            bindings[obj.name] = Binding(obj.name, merged, gap, len(members[d]) - 1)
    unmatched = tuple(obj.name for d, obj in enumerate(declared) if d not in members)
    return SceneSegmentation(
        MappingProxyType(bindings), unmatched, tuple(clusters[c] for c in leftovers)
    )


def segment_scene(
    frames: CameraFrame | Sequence[CameraFrame],
    declared: Sequence[DeclaredObject],
    cloud_config: CloudConfig | None = None,
    config: SegmentationConfig | None = None,
) -> SceneSegmentation:
    """Perceive the declared objects in one or more frames of a static scene.

    Args:
        frames: One capture, or several (merged in the world frame).
        declared: What the robot is told is on the table (see :func:`declared_objects`).
        cloud_config: Table removal parameters; default :class:`CloudConfig`.
        config: Clustering and binding parameters; default :class:`SegmentationConfig`.

    Returns:
        The bindings, the unmatched objects and clusters, and the object cloud.

    Raises:
        PerceptionError: No frames, no table in view, or duplicate declared names.
    """
    cloud = extract_object_points(frames, cloud_config)
    clusters = cluster_points(cloud.points, config)
    result = bind_clusters(clusters, declared, config)
    return SceneSegmentation(
        result.bindings, result.unmatched_objects, result.unmatched_clusters, cloud
    )
