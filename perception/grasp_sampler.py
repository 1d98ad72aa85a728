"""Antipodal grasps of pliers or tongs on an action part's point cloud.

The authors' ``grasp.csv`` gives, per object, the number of grasp poses a pliers/tongs handle
finds on it (0 = it cannot hold the part). :func:`sample_antipodal_grasps` computes that number
from points, for given jaws (``worlds.object_spec.GraspTool``: opening ``jaw_width_m`` W and
length ``jaw_depth_m`` D). The model of the tool is two parallel jaw plates, W apart when
open, D long along the approach direction and ``jaw_height_m`` H across it, ``jaw_thickness_m``
T thick, joined at the back (the throat) to the tool's body:

1. **Normals**: the points are voxel-downsampled and normals estimated with open3d (PCA of a
   radius neighbourhood). Their sign is not used, so partial, unoriented clouds work.
2. **Antipodal pairs**: seeded first contacts p1 are drawn; every point p2 within W of p1 is a
   second contact candidate. With closing axis a = (p2 - p1) / |p2 - p1|, the pair is
   antipodal when a lies inside the friction cone at both contacts: the angle between a and
   each contact's normal line is at most atan(mu) (Nguyen's condition for a two-finger
   force-closure grasp with Coulomb friction). The separation must be in
   [``min_width_m``, W]. Per first contact the pair with the best friction margin is kept.
3. **Depth and collisions**: for ``approach_directions`` approach directions b perpendicular to
   a, the jaws slide in along b until the fingertips are ``min_insertion_m`` past the
   contacts. In the grasp frame (u along a, v along b, w = a x b, origin at the contacts'
   midpoint), points with |w| <= H / 2 then must not lie (i) behind the throat, v < m - D
   with |u| <= W / 2 + T, or (ii) in the swept path of a jaw plate, W / 2 < |u| <= W / 2 + T
   with v <= m (m = ``min_insertion_m``). The grasp's depth is how far the part reaches into
   the jaws, m - min v over the points between the jaws; (i) says it is at most D.
4. **Deduplication**: grasps whose centres are within ``dedup_distance_m`` and whose closing
   axes and approach directions are within ``dedup_angle_deg`` count once.

The sampler looks at the part's points only: the table and other objects are not obstacles
here. A part seen from one side lacks its far face, so pairs across it are not found; merge
views or scan the part before counting.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import open3d as o3d
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.point_cloud import TablePlane, as_points, to_open3d
from toolsmith.worlds.object_spec import GraspTool


@dataclass(frozen=True)
class GraspSamplerConfig:
    """Parameters of :func:`sample_antipodal_grasps`.

    Attributes:
        friction_coefficient: Coulomb friction mu between jaw and part; the friction cone's
            half-angle is atan(mu). 0.5 (26.6 deg) is typical of dry plastic or steel jaws on
            wood, plastic or metal (``worlds.materials`` lists 0.3-0.6 for such pairs).
        samples: How many first contacts are drawn.
        voxel_size_m: Downsampling voxel (m); 0 keeps every point.
        normal_radius_m: Radius of the normal-estimation neighbourhood (m); about five times
            the depth noise of a D435-like camera at 1 m, so that camera clouds get usable normals.
        normal_neighbours: At most this many neighbours per normal.
        min_width_m: The smallest contact separation accepted (m).
        approach_directions: Approach directions tried per contact pair, evenly spaced
            around the closing axis.
        jaw_height_m: Extent H of the jaw plates across the approach direction (m).
        jaw_thickness_m: Thickness T of each jaw plate (m).
        min_insertion_m: How far past the contacts the fingertips go (m).
        dedup_distance_m: Grasps whose centres are closer than this (m) ...
        dedup_angle_deg: ... and whose axes and approaches differ by less than this are one.
        max_candidates: At most this many distinct antipodal pairs are checked for depth and
            collisions, best friction margin first.
        collision_voxel_m: The depth and collision checks read the part on a voxel grid this
            fine (m), which bounds their cost on large parts; depths are good to about half
            of it. 0 uses the sampler's points.
        seed: Seed of the first-contact draw.
    """

    friction_coefficient: float = 0.5
    samples: int = 400
    voxel_size_m: float = 0.002
    normal_radius_m: float = 0.01
    normal_neighbours: int = 40
    min_width_m: float = 0.001
    approach_directions: int = 8
    jaw_height_m: float = 0.01
    jaw_thickness_m: float = 0.003
    min_insertion_m: float = 0.003
    dedup_distance_m: float = 0.005
    dedup_angle_deg: float = 15.0
    max_candidates: int = 400
    collision_voxel_m: float = 0.004
    seed: int = 0

    def __post_init__(self) -> None:
        """Check ranges.

        Raises:
            PerceptionError: Naming the bad field.
        """
        positive = (
            "friction_coefficient", "normal_radius_m", "min_width_m", "jaw_height_m",
            "dedup_distance_m", "dedup_angle_deg",
        )  # fmt: skip
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise PerceptionError(f"GraspSamplerConfig: {name}: expected > 0, got {value!r}")
        for name in ("voxel_size_m", "jaw_thickness_m", "min_insertion_m", "collision_voxel_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise PerceptionError(f"GraspSamplerConfig: {name}: expected >= 0, got {value!r}")
        for name in ("samples", "normal_neighbours", "approach_directions", "max_candidates"):
            if getattr(self, name) < 1:
                raise PerceptionError(
                    f"GraspSamplerConfig: {name}: expected >= 1, got {getattr(self, name)}"
                )

    @property
    def cone_cosine(self) -> float:
        """Cosine of the friction cone's half-angle atan(mu)."""
        return 1.0 / math.sqrt(1.0 + self.friction_coefficient**2)


@dataclass(frozen=True, eq=False)
class AntipodalGrasp:
    """One grasp of the part between the jaws.

    Attributes:
        contacts: (2, 3) float64 contact points, in the frame of the input points, m.
        closing_axis: (3,) float64 unit vector from the first contact to the second.
        approach: (3,) float64 unit direction the jaws move in to reach the part.
        width_m: Distance between the contacts (m).
        depth_m: How far the part reaches into the jaws, from the fingertips (m).
        cone_angle_deg: The larger angle between the closing axis and a contact's normal line.
    """

    contacts: NDArray[np.float64]
    closing_axis: NDArray[np.float64]
    approach: NDArray[np.float64]
    width_m: float
    depth_m: float
    cone_angle_deg: float

    def __post_init__(self) -> None:
        """Check shapes and unit directions; store read-only copies.

        Raises:
            PerceptionError: A bad shape, a direction that is not a unit vector, or a width or
                depth that is negative.
        """
        contacts = np.array(self.contacts, dtype=np.float64)
        if contacts.shape != (2, 3) or not np.all(np.isfinite(contacts)):
            raise PerceptionError(
                f"AntipodalGrasp: contacts: expected (2, 3), got {contacts.shape}"
            )
        for name in ("closing_axis", "approach"):
            vector = np.array(getattr(self, name), dtype=np.float64)
            if vector.shape != (3,) or abs(float(np.linalg.norm(vector)) - 1.0) > 1e-6:
                raise PerceptionError(f"AntipodalGrasp: {name}: expected a (3,) unit vector")
            vector.setflags(write=False)
            object.__setattr__(self, name, vector)
        if not (self.width_m >= 0 and self.depth_m >= 0):
            raise PerceptionError(
                f"AntipodalGrasp: width_m, depth_m: expected >= 0, got {self.width_m}, "
                f"{self.depth_m}"
            )
        contacts.setflags(write=False)
        object.__setattr__(self, "contacts", contacts)

    @property
    def centre(self) -> NDArray[np.float64]:
        """(3,) float64 midpoint of the contacts, m: where the jaws close."""
        return np.asarray(self.contacts.mean(axis=0), dtype=np.float64)


@dataclass(frozen=True, eq=False)
class GraspSet:
    """The grasps found on one part.

    Attributes:
        grasps: Distinct valid grasps, best friction margin first.
        antipodal_pairs: First contacts with a second contact that passes the width and
            friction tests (before deduplication and the depth and collision checks).
        points: Points the sampler worked on, after downsampling.
    """

    grasps: tuple[AntipodalGrasp, ...]
    antipodal_pairs: int
    points: int

    @property
    def count(self) -> int:
        """The number of distinct grasp poses (0: the tool cannot hold the part)."""
        return len(self.grasps)


@dataclass(frozen=True)
class _Pairs:
    """Antipodal contact pairs: indices (K,) into the points, axes (K, 3), widths, cosines."""

    first: NDArray[np.intp]
    second: NDArray[np.intp]
    axes: NDArray[np.float64]
    widths: NDArray[np.float64]
    cosines: NDArray[np.float64]


@dataclass(frozen=True)
class _Surface:
    """Points (N, 3) with unit normals (N, 3); ``oriented`` when the normals point outwards."""

    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    oriented: bool


def _surface(
    points: NDArray[np.float64],
    config: GraspSamplerConfig,
    viewpoint: NDArray[np.float64] | None,
    support: TablePlane | None,
) -> _Surface:
    """Downsample, estimate normals, orient them to the viewpoint, and add the underside."""
    cloud = to_open3d(points)
    if config.voxel_size_m > 0:
        cloud = cloud.voxel_down_sample(config.voxel_size_m)
    cloud.estimate_normals(
        o3d.geometry.KDTreeSearchParamHybrid(config.normal_radius_m, config.normal_neighbours)
    )
    if viewpoint is not None:
        cloud.orient_normals_towards_camera_location(viewpoint)
    normals = np.asarray(cloud.normals)
    normals = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    seen = np.asarray(cloud.points)
    if support is None:
        return _Surface(seen, normals, viewpoint is not None)
    heights = support.height_m(seen)
    raised = seen[heights > config.min_width_m]
    under = to_open3d(raised - np.outer(support.height_m(raised), support.normal))
    if config.voxel_size_m > 0:
        under = under.voxel_down_sample(config.voxel_size_m)
    bottom = np.asarray(under.points).reshape(-1, 3)
    down = np.broadcast_to(-support.normal, bottom.shape)
    return _Surface(
        np.concatenate([seen, bottom]), np.concatenate([normals, down]), viewpoint is not None
    )


def _antipodal_pairs(surface: _Surface, width_m: float, config: GraspSamplerConfig) -> _Pairs:
    """Return the pairs of a seeded draw of first contacts that pass the width and cone tests."""
    points, normals = surface.points, surface.normals
    rng = np.random.default_rng(config.seed)
    first = rng.choice(len(points), size=min(config.samples, len(points)), replace=False)
    near = cKDTree(points).query_ball_point(points[first], r=width_m)
    counts = np.array([len(n) for n in near], dtype=np.intp)
    i = np.repeat(first, counts)
    j = np.concatenate([np.asarray(n, dtype=np.intp) for n in near]) if len(i) else i
    offsets = points[j] - points[i]
    widths = np.linalg.norm(offsets, axis=1)
    ok = (widths >= config.min_width_m) & (widths <= width_m)
    i, j, widths = i[ok], j[ok], widths[ok]
    axes = offsets[ok] / widths[:, None]
    # Outward normals: the first contact's normal points away from the second and vice versa.
    cos_i = -np.sum(normals[i] * axes, axis=1)
    cos_j = np.sum(normals[j] * axes, axis=1)
    if not surface.oriented:
        cos_i, cos_j = np.abs(cos_i), np.abs(cos_j)
    cosines = np.minimum(cos_i, cos_j)
    keep = np.flatnonzero(cosines >= config.cone_cosine)
    # Second contacts of one first contact form a patch and give nearly one grasp: keep the
    # pair with the best friction margin per first contact.
    order = keep[np.lexsort((-cosines[keep], i[keep]))]
    best = order[np.r_[True, np.diff(i[order]) != 0]] if len(order) else order
    return _Pairs(i[best], j[best], axes[best], widths[best], cosines[best])


def _distinct(
    centres: NDArray[np.float64],
    axes: NDArray[np.float64],
    approaches: NDArray[np.float64] | None,
    config: GraspSamplerConfig,
) -> list[int]:
    """Return the indices of greedily kept distinct grasps, in input (best-first) order.

    Closing axes compare without sign (the jaws are symmetric); approaches with sign.
    """
    cos_limit = math.cos(math.radians(config.dedup_angle_deg))
    kept: list[int] = []
    for k in range(len(centres)):
        if kept:
            close = np.linalg.norm(centres[kept] - centres[k], axis=1) <= config.dedup_distance_m
            close &= np.abs(axes[kept] @ axes[k]) >= cos_limit
            if approaches is not None:
                close &= approaches[kept] @ approaches[k] >= cos_limit
            if np.any(close):
                continue
        kept.append(k)
    return kept


def _approach_directions(axis: NDArray[np.float64], count: int) -> NDArray[np.float64]:
    """Return (count, 3) unit directions perpendicular to ``axis``, evenly spaced around it."""
    reference = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    first = np.cross(axis, reference)
    first /= np.linalg.norm(first)
    second = np.cross(axis, first)
    angles = 2.0 * np.pi * np.arange(count) / count
    return np.asarray(
        np.cos(angles)[:, None] * first + np.sin(angles)[:, None] * second, dtype=np.float64
    )


def _feasible_approaches(
    points: NDArray[np.float64],
    centre: NDArray[np.float64],
    axis: NDArray[np.float64],
    jaws: GraspTool,
    config: GraspSamplerConfig,
) -> list[tuple[NDArray[np.float64], float]]:
    """Return (approach, depth) for every approach along which the jaws fit the part."""
    directions = _approach_directions(axis, config.approach_directions)
    half_open, insertion = jaws.jaw_width_m / 2.0, config.min_insertion_m
    relative = points - centre
    # Only points in the slab of the open jaws and their plates can touch or enter them.
    relative = relative[np.abs(relative @ axis) <= half_open + config.jaw_thickness_m]
    u = np.abs(relative @ axis)[:, None]
    v = relative @ directions.T
    w = np.abs(relative @ np.cross(axis, directions).T)
    in_band = w <= config.jaw_height_m / 2.0
    outer = u <= half_open + config.jaw_thickness_m
    throat = in_band & outer & (v < insertion - jaws.jaw_depth_m)
    jaw_path = in_band & outer & (u > half_open) & (v <= insertion)
    between = in_band & (u <= half_open)
    deepest = np.min(np.where(between, v, 0.0), axis=0)
    ok = ~np.any(throat | jaw_path, axis=0)
    return [(directions[k], float(insertion - deepest[k])) for k in np.flatnonzero(ok)]


def _grasps(
    pairs: _Pairs,
    points: NDArray[np.float64],
    obstacle: NDArray[np.float64],
    jaws: GraspTool,
    config: GraspSamplerConfig,
) -> list[AntipodalGrasp]:
    """Return a grasp per feasible approach of the distinct pairs, best friction margin first."""
    order = np.argsort(-pairs.cosines, kind="stable")
    centres = (points[pairs.first] + points[pairs.second])[order] / 2.0
    candidates = _distinct(centres, pairs.axes[order], None, config)[: config.max_candidates]
    grasps: list[AntipodalGrasp] = []
    for k in candidates:
        n = order[k]
        contacts = np.stack([points[pairs.first[n]], points[pairs.second[n]]])
        axis, width = pairs.axes[n], float(pairs.widths[n])
        angle = math.degrees(math.acos(min(1.0, float(pairs.cosines[n]))))
        for approach, depth in _feasible_approaches(obstacle, centres[k], axis, jaws, config):
            grasps.append(AntipodalGrasp(contacts, axis, approach, width, depth, angle))
    return grasps


def sample_antipodal_grasps(
    points: NDArray[np.float64],
    jaws: GraspTool,
    config: GraspSamplerConfig | None = None,
    *,
    viewpoint: NDArray[np.float64] | None = None,
    support: TablePlane | None = None,
) -> GraspSet:
    """Sample antipodal grasps of pliers or tongs on a part's points.

    Args:
        points: (N, 3) float64 points of the part (N >= 2), any Cartesian frame, m; the
            grasps come back in the same frame.
        jaws: The tool's jaw opening and depth.
        config: Sampler parameters; default :class:`GraspSamplerConfig`.
        viewpoint: (3,) float64 position of the camera that saw the points, same frame, m.
            Normals are then oriented towards it (outwards) and the friction test is
            sign-aware; without it, normal lines are compared without sign, which suits
            complete clouds (scans, models) and lets noisy normals pass more often.
        support: The plane the part rests on. The hidden underside is then taken to be the
            visible points' projection onto it, with outward normals pointing into the plane:
            a flat part lying on the table becomes a plate as thick as it stands high.

    Returns:
        The distinct valid grasps (``count`` is the number, 0 when the part cannot be held).

    Raises:
        PointCloudError: The points are not (N, 3) and finite with N >= 2.
    """
    config = config or GraspSamplerConfig()
    eye = None if viewpoint is None else np.asarray(viewpoint, dtype=np.float64).reshape(3)
    surface = _surface(as_points(points, "grasp points", min_count=2), config, eye, support)
    pairs = _antipodal_pairs(surface, jaws.jaw_width_m, config)
    cloud = surface.points
    obstacle = cloud
    if config.collision_voxel_m > 0:
        obstacle = np.asarray(to_open3d(cloud).voxel_down_sample(config.collision_voxel_m).points)
    grasps = _grasps(pairs, cloud, obstacle, jaws, config)
    if grasps:
        distinct = _distinct(
            np.array([g.centre for g in grasps]),
            np.array([g.closing_axis for g in grasps]),
            np.array([g.approach for g in grasps]),
            config,
        )
        grasps = [grasps[k] for k in distinct]
    return GraspSet(tuple(grasps), len(pairs.first), len(cloud))
