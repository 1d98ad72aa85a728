"""Camera frames to a world-frame cloud of the objects on the table, with open3d.

The pipeline, per call of :func:`extract_object_points`:

1. **Back-projection**: each frame's depth becomes world points (``worlds.camera``'s pinhole
   model), kept organised as an (H, W, 3) image so that image-space filters apply.
2. **Workspace crop**: points outside a box (default: above the table top of
   :mod:`worlds.layout`, up to the largest object size over it) are dropped; the box only bounds
   the search, the table itself is still estimated.
3. **Table plane**: the cropped points of all frames are voxel-downsampled and a plane is fitted
   with a seeded RANSAC of this module's own, then refitted by least squares to the
   full-resolution inliers (voxel averages at the table's edges and at object feet pull a
   RANSAC fit off level by a few tenths of a millimetre, which thin objects cannot afford).
   open3d's ``segment_plane`` is not used: its RANSAC runs on several threads and, even
   seeded, returned one of two planes for the same frame from call to call, and the perceived
   objects with it.
4. **Height test**: a pixel is an object point when it and at least two of its eight
   neighbours are more than ``min_height_m`` above the plane, or when the median height of
   its ``smoothing_px`` x ``smoothing_px`` window is above ``min_smoothed_height_m``. The
   first test keeps structures one pixel wide (a bowl's rim seen from above) but not a lone
   pixel of noise, which is unlikely to have two neighbours as high. The second finds flat
   objects whose height is about the depth noise (a 2 mm coin): the window median has about
   a fifth of a pixel's noise yet keeps edges sharp. "Median above t" is computed exactly as
   "more than half the window above t", a box filter on a boolean image; holes count as
   table. Points below the plane or more than ``max_height_m`` above it are dropped.
5. **Clean-up**: the kept points of all frames are merged, voxel-downsampled (this also fuses
   overlapping views) and passed through open3d's statistical outlier removal.

A missing return (depth 0) is simply absent; the plane fit and the height test see only real
returns.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import open3d as o3d
from numpy.typing import NDArray
from scipy import ndimage

from toolsmith.perception.errors import PerceptionError, PointCloudError
from toolsmith.worlds.camera import CameraFrame, depth_to_points
from toolsmith.worlds.layout import TABLE_TOP_Z_M, table_top_bounds_m
from toolsmith.worlds.object_spec import MAX_SIZE_M


def as_points(values: object, what: str = "points", min_count: int = 0) -> NDArray[np.float64]:
    """Return ``values`` as a read-only (N, 3) float64 array after checking it.

    Args:
        values: Anything ``np.asarray`` turns into an (N, 3) array of finite numbers.
        what: What the array is, for the error message.
        min_count: The fewest rows accepted.

    Raises:
        PointCloudError: The shape is not (N, 3), a value is not finite, or N < ``min_count``.
    """
    try:
        points = np.array(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise PointCloudError(f"{what}: expected an (N, 3) array of numbers ({exc})") from exc
    if points.ndim != 2 or points.shape[1] != 3:
        raise PointCloudError(f"{what}: expected shape (N, 3), got {points.shape}")
    if not np.all(np.isfinite(points)):
        raise PointCloudError(f"{what}: expected finite values")
    if len(points) < min_count:
        raise PointCloudError(f"{what}: expected at least {min_count} points, got {len(points)}")
    points.setflags(write=False)
    return points


def to_open3d(points: NDArray[np.float64]) -> o3d.geometry.PointCloud:
    """Return an open3d cloud of (N, 3) float64 points (any frame, m)."""
    return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.array(points, dtype=np.float64)))


def _default_min_corner() -> tuple[float, float, float]:
    x_min, _, y_min, _ = table_top_bounds_m()
    return (x_min, y_min, TABLE_TOP_Z_M - 0.03)


def _default_max_corner() -> tuple[float, float, float]:
    _, x_max, _, y_max = table_top_bounds_m()
    return (x_max, y_max, TABLE_TOP_Z_M + MAX_SIZE_M + 0.05)


@dataclass(frozen=True)
class CloudConfig:
    """Parameters of :func:`extract_object_points`; the defaults suit the tabletop camera.

    Attributes:
        workspace_min_m: Lower corner (x, y, z) of the crop box, world frame, m; default the
            table top's corners, 3 cm below its surface.
        workspace_max_m: Upper corner of the crop box, world frame, m; default 0.4 m above the
            table top (the catalogue's largest object is 0.35 m).
        voxel_size_m: Edge of the downsampling voxels (m); 3 mm keeps a 2.5 cm coin at about 50
            points while a 640 x 480 frame of the table shrinks about fivefold.
        plane_distance_m: RANSAC inlier distance (m): about 2.5 sigma of the height noise of a
            D435-like camera at 1 m (1.5 mm).
        plane_iterations: RANSAC iterations.
        plane_refits: Least-squares refits of the plane to its full-resolution inliers.
        plane_sample_step: The plane is fitted to every this-many-th workspace point (a
            640 x 480 view of the table has about 180 000; a quarter fix a plane as well).
        max_tilt_deg: The table plane's normal must be within this of world +z.
        min_height_m: A pixel higher than this (m) with two neighbours as high is an object
            point: about 2.3 sigma of the height noise at 1 m.
        min_smoothed_height_m: The threshold on a pixel's ``smoothing_px`` window-median height
            (m); above one quantisation step of the depth (1 mm of depth is up to 1 mm of
            height), which a median of quantised depths can reach on the bare table.
        smoothing_px: Side of the wide median window (odd, pixels); 1 disables that test.
        max_height_m: Points higher than this above the plane are dropped (m).
        outlier_neighbours: Neighbours of the statistical outlier removal.
        outlier_std_ratio: A point whose mean neighbour distance is more than this many standard
            deviations above the cloud's average is an outlier.
        seed: Seed of the RANSAC's samples.
    """

    workspace_min_m: tuple[float, float, float] = field(default_factory=_default_min_corner)
    workspace_max_m: tuple[float, float, float] = field(default_factory=_default_max_corner)
    voxel_size_m: float = 0.003
    plane_distance_m: float = 0.004
    plane_iterations: int = 400
    plane_refits: int = 2
    plane_sample_step: int = 4
    max_tilt_deg: float = 15.0
    min_height_m: float = 0.0035
    min_smoothed_height_m: float = 0.0014
    smoothing_px: int = 5
    max_height_m: float = MAX_SIZE_M + 0.03
    outlier_neighbours: int = 12
    outlier_std_ratio: float = 2.5
    seed: int = 0

    def __post_init__(self) -> None:
        """Check sizes, counts and the crop box.

        Raises:
            PerceptionError: Naming the bad field.
        """
        for name in ("voxel_size_m", "plane_distance_m", "max_height_m", "outlier_std_ratio"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise PerceptionError(f"CloudConfig: {name}: expected > 0, got {value!r}")
        for name in ("min_height_m", "min_smoothed_height_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0 <= value < self.max_height_m):
                raise PerceptionError(
                    f"CloudConfig: {name}: expected in [0, max_height_m), got {value!r}"
                )
        if self.smoothing_px < 1 or self.smoothing_px % 2 == 0:
            raise PerceptionError(
                f"CloudConfig: smoothing_px: expected an odd number >= 1, got {self.smoothing_px}"
            )
        for name in ("plane_iterations", "plane_sample_step", "outlier_neighbours"):
            if getattr(self, name) < 1:
                raise PerceptionError(
                    f"CloudConfig: {name}: expected >= 1, got {getattr(self, name)}"
                )
        if not 0 < self.max_tilt_deg < 90:
            raise PerceptionError(
                f"CloudConfig: max_tilt_deg: expected in (0, 90), got {self.max_tilt_deg}"
            )
        low, high = np.asarray(self.workspace_min_m), np.asarray(self.workspace_max_m)
        if low.shape != (3,) or high.shape != (3,) or not np.all(low < high):
            raise PerceptionError(
                f"CloudConfig: workspace_min_m, workspace_max_m: expected 3 numbers each with "
                f"min < max, got {self.workspace_min_m}, {self.workspace_max_m}"
            )


@dataclass(frozen=True, eq=False)
class TablePlane:
    """The support plane: points x on it satisfy ``normal @ x + offset_m == 0``.

    Attributes:
        normal: (3,) float64 unit normal, world frame, pointing up (positive z component).
        offset_m: Signed offset of the plane (m).
        inliers: How many full-resolution points the final fit used.
    """

    normal: NDArray[np.float64]
    offset_m: float
    inliers: int

    def __post_init__(self) -> None:
        """Check the normal is a finite unit vector pointing up; store a read-only copy.

        Raises:
            PointCloudError: If it is not.
        """
        normal = np.array(self.normal, dtype=np.float64)
        if normal.shape != (3,) or not np.all(np.isfinite(normal)):
            raise PointCloudError(f"TablePlane: normal: expected 3 finite numbers, got {normal}")
        if abs(float(np.linalg.norm(normal)) - 1.0) > 1e-6 or normal[2] <= 0:
            raise PointCloudError(f"TablePlane: normal: expected a unit vector up, got {normal}")
        normal.setflags(write=False)
        object.__setattr__(self, "normal", normal)
        object.__setattr__(self, "offset_m", float(self.offset_m))

    def height_m(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the signed heights (m) above the plane of (..., 3) world points."""
        return np.asarray(points @ self.normal + self.offset_m, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class ObjectCloud:
    """What :func:`extract_object_points` found: object points and the table under them.

    Attributes:
        points: (N, 3) float64 object points (table removed, downsampled, cleaned), world
            frame, m.
        colours: (N, 3) float64 mean RGB of each point's voxel, in [0, 1].
        plane: The table plane.
        frames: How many frames were merged.
        workspace_points: How many back-projected points fell inside the crop box.
    """

    points: NDArray[np.float64]
    colours: NDArray[np.float64]
    plane: TablePlane
    frames: int
    workspace_points: int

    def __post_init__(self) -> None:
        """Check shapes; store read-only copies.

        Raises:
            PointCloudError: If points and colours are not both (N, 3) and finite.
        """
        points = as_points(self.points, "ObjectCloud.points")
        colours = as_points(self.colours, "ObjectCloud.colours")
        if colours.shape != points.shape:
            raise PointCloudError(
                f"ObjectCloud: colours: expected shape {points.shape}, got {colours.shape}"
            )
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "colours", colours)


@dataclass(frozen=True)
class _FrameView:
    """One frame, back-projected: organised points, which are in the crop box, and colours."""

    points: NDArray[np.float64]
    in_box: NDArray[np.bool_]
    colours: NDArray[np.float64]


def _frame_view(frame: CameraFrame, config: CloudConfig) -> _FrameView:
    """Back-project a frame into an organised (H, W, 3) world cloud and mark the crop box."""
    valid = frame.valid
    organised = np.zeros((*valid.shape, 3))
    organised[valid] = depth_to_points(frame)
    low, high = np.asarray(config.workspace_min_m), np.asarray(config.workspace_max_m)
    in_box = valid & np.all((organised >= low) & (organised <= high), axis=-1)
    return _FrameView(organised, in_box, frame.rgb.astype(np.float64) / 255.0)


def fit_table_plane(points: NDArray[np.float64], config: CloudConfig) -> TablePlane:
    """Fit the dominant, nearly horizontal plane: RANSAC on a voxel grid, then refits.

    Args:
        points: (N, 3) float64 world points, m, mostly the table.
        config: Voxel size, RANSAC and refit settings, the tilt limit and the seed.

    Returns:
        The plane, normal up.

    Raises:
        PerceptionError: Too few points, or the dominant plane is tilted beyond
            ``max_tilt_deg`` (no table in view).
    """
    if len(points) < 3:
        raise PerceptionError(
            f"table plane: need at least 3 points in the workspace, got {len(points)}"
        )
    grid = np.asarray(to_open3d(points).voxel_down_sample(config.voxel_size_m).points)
    if len(grid) < 3:
        raise PerceptionError("table plane: the workspace points span fewer than 3 voxels")
    normal, offset = ransac_plane(grid, config.plane_distance_m, config.plane_iterations,
                                  config.seed)  # fmt: skip
    inliers = np.abs(points @ normal + offset) <= config.plane_distance_m
    for _ in range(config.plane_refits):
        if inliers.sum() < 3:
            break
        centre = points[inliers].mean(axis=0)
        # The normal is the direction of least spread; an SVD of the 3 x 3 scatter is exact.
        _, _, vt = np.linalg.svd(np.cov((points[inliers] - centre).T))
        normal, offset = vt[2], -float(vt[2] @ centre)
        inliers = np.abs(points @ normal + offset) <= config.plane_distance_m
    if normal[2] < 0:
        normal, offset = -normal, -offset
    tilt = math.degrees(math.acos(min(1.0, float(normal[2]))))
    if tilt > config.max_tilt_deg:
        raise PerceptionError(
            f"table plane: the dominant plane is tilted {tilt:.1f} deg from horizontal "
            f"(limit {config.max_tilt_deg} deg): no table in view"
        )
    return TablePlane(normal / np.linalg.norm(normal), offset, int(inliers.sum()))


def ransac_plane(
    points: NDArray[np.float64], distance_m: float, iterations: int, seed: int
) -> tuple[NDArray[np.float64], float]:
    """Return the plane through the most points: RANSAC on seeded triples, one thread.

    Each iteration draws three points (``numpy``'s generator seeded with ``seed``); the plane
    through them with the most points within ``distance_m`` wins, the first drawn on a tie.
    The same points and seed give the same plane on every call.

    Args:
        points: (N, 3) float64 points, N >= 3.
        distance_m: Inlier distance (m).
        iterations: Triples drawn.
        seed: Seed of the draws.

    Returns:
        The unit normal and the offset ``d`` of ``normal . x + d = 0``.

    Raises:
        PerceptionError: Every triple drawn was collinear (no plane).
    """
    rng = np.random.default_rng(seed)
    triples = points[rng.integers(0, len(points), size=(iterations, 3))]
    normals = np.cross(triples[:, 1] - triples[:, 0], triples[:, 2] - triples[:, 0])
    lengths = np.linalg.norm(normals, axis=1)
    usable = lengths > 1e-12
    if not usable.any():
        raise PerceptionError("table plane: every RANSAC sample was collinear")
    normals = normals[usable] / lengths[usable, None]
    offsets = -np.einsum("ij,ij->i", normals, triples[usable, 0])
    counts = np.empty(len(normals), dtype=np.int64)
    batch = max(1, 2_000_000 // len(points))
    for start in range(0, len(normals), batch):
        block = slice(start, start + batch)
        heights = points @ normals[block].T + offsets[block]
        counts[block] = (np.abs(heights) <= distance_m).sum(axis=0)
    best = int(np.argmax(counts))
    return normals[best], float(offsets[best])


def _share_above(height: NDArray[np.float64], threshold: float, window: int) -> NDArray[np.float64]:
    """Return, per pixel, the share of its ``window`` x ``window`` neighbourhood > threshold.

    Pixels past the image border count as not above.
    """
    above = (height > threshold).astype(np.float64)
    return np.asarray(ndimage.uniform_filter(above, window, mode="constant"), dtype=np.float64)


def _object_mask(view: _FrameView, plane: TablePlane, config: CloudConfig) -> NDArray[np.bool_]:
    """Return the (H, W) pixels of a frame that belong to objects on the plane."""
    height = np.where(view.in_box, plane.height_m(view.points), 0.0)
    # The pixel and two of its neighbours; 2.5 / 9 leaves room for the filter's rounding.
    keep = (height > config.min_height_m) & (_share_above(height, config.min_height_m, 3) > 2.5 / 9)
    if config.smoothing_px > 1:
        # The window's median is above t exactly when more than half of the window is.
        keep |= _share_above(height, config.min_smoothed_height_m, config.smoothing_px) > 0.5
    # A point below the plane is on no object, whatever its window says (the rim of a box
    # top has the table in its window, and the table next to it the box).
    return view.in_box & keep & (height > 0.0) & (height <= config.max_height_m)


def extract_object_points(
    frames: CameraFrame | Sequence[CameraFrame], config: CloudConfig | None = None
) -> ObjectCloud:
    """Return the points of the objects on the table seen in one or more frames.

    Args:
        frames: One capture, or several (of one static scene, from any cameras); their points
            are merged in the world frame.
        config: Pipeline parameters; default :class:`CloudConfig`.

    Returns:
        The object points (possibly none), their colours and the table plane.

    Raises:
        PerceptionError: No frames, no points in the workspace, or no horizontal table plane.
    """
    config = config or CloudConfig()
    frame_list = [frames] if isinstance(frames, CameraFrame) else list(frames)
    if not frame_list:
        raise PerceptionError("extract_object_points: expected at least one frame, got none")
    views = [_frame_view(frame, config) for frame in frame_list]
    workspace = np.concatenate([v.points[v.in_box] for v in views])
    plane = fit_table_plane(workspace[:: config.plane_sample_step], config)
    masks = [_object_mask(view, plane, config) for view in views]
    cloud = to_open3d(np.concatenate([v.points[m] for v, m in zip(views, masks, strict=True)]))
    colours = np.concatenate([v.colours[m] for v, m in zip(views, masks, strict=True)])
    cloud.colors = o3d.utility.Vector3dVector(colours)
    cloud = cloud.voxel_down_sample(config.voxel_size_m)
    if len(cloud.points) > config.outlier_neighbours:
        cloud, _ = cloud.remove_statistical_outlier(
            config.outlier_neighbours, config.outlier_std_ratio
        )
    return ObjectCloud(
        np.asarray(cloud.points).reshape(-1, 3),
        np.asarray(cloud.colors).reshape(-1, 3),
        plane,
        len(frame_list),
        len(workspace),
    )
