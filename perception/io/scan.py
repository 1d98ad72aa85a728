"""Real object scans: a ``.ply`` cloud read and checked to be a plausible scan of one object.

:func:`read_ply` reads any well-formed PLY file. A cloud given to ``toolsmith score`` or
``toolsmith features`` must also be a scan of one tabletop object in metres, as the real scans
are (camera frame, an object about 1.2 m from the camera, under 0.15 m across), so
:func:`read_scan` refuses, naming the file and what it found:

- infinite coordinates (``nan`` is PCL's mark of a missing point and is dropped by the reader);
- a coordinate farther than :data:`MAX_DISTANCE_M` from the origin, or a bounding box wider than
  :data:`MAX_EXTENT_M` (a file in millimetres or centimetres, or points of a whole room);
- fewer than :data:`MIN_DISTINCT_POINTS` distinct points, or points that all lie on one line.

Such clouds would otherwise fail deep inside the descriptor or open3d's voxel grid with a message
naming no file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from toolsmith.perception.errors import PointCloudError
from toolsmith.perception.io.ply import PointCloud, read_ply

MAX_EXTENT_M = 2.0
"""Widest bounding-box side (m) of an object scan; the real scans are under 0.15 m."""

MAX_DISTANCE_M = 20.0
"""Farthest a scanned point may lie from the frame's origin (m); the real scans are under 1.4 m."""

MIN_DISTINCT_POINTS = 10
"""Fewest distinct points a scan needs for a shape descriptor."""

LINE_TOLERANCE_M = 1e-5
"""Root-mean-square distance (m) from their principal line below which points lie on one line
(a float32 file rounds a straight line by about 1e-7 m)."""


def check_scan(cloud: PointCloud, name: str | None = None) -> PointCloud:
    """Return ``cloud`` if it is a plausible scan of one object in metres.

    Args:
        cloud: The cloud (finite points, as :class:`PointCloud` holds them).
        name: How messages name it (default: ``cloud.name``, the file name of a read cloud).

    Returns:
        The same cloud.

    Raises:
        PointCloudError: Too few distinct points, points on one line, or coordinates or an
            extent beyond the limits (the file, what was found and what was expected named).
    """
    shown = cloud.name if name is None else name
    points = cloud.points
    distinct = len(np.unique(points, axis=0)) if len(points) else 0
    if distinct < MIN_DISTINCT_POINTS:
        raise PointCloudError(
            f"{shown}: {distinct} distinct points; need at least {MIN_DISTINCT_POINTS}"
        )
    farthest = float(np.abs(points).max())
    if farthest > MAX_DISTANCE_M:
        raise PointCloudError(
            f"{shown}: a coordinate of {farthest:.4g} m; expected an object scan in metres "
            f"within {MAX_DISTANCE_M:g} m of the camera (is the file in another unit?)"
        )
    extent = float((points.max(axis=0) - points.min(axis=0)).max())
    if extent > MAX_EXTENT_M:
        raise PointCloudError(
            f"{shown}: the points span {extent:.4g} m; expected one object scanned in metres, "
            f"under {MAX_EXTENT_M:g} m across (is the file in another unit?)"
        )
    spread = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    if float(np.hypot(spread[1], spread[2])) / np.sqrt(len(points)) < LINE_TOLERANCE_M:
        raise PointCloudError(f"{shown}: all {distinct} distinct points lie on one line")
    return cloud


def read_scan(path: Path | str) -> PointCloud:
    """Read a ``.ply`` object scan and check it (see :func:`check_scan`).

    Args:
        path: The ``.ply`` file.

    Returns:
        The cloud, named after the file, in metres.

    Raises:
        PlyFormatError: The file cannot be read or is not a well-formed PLY file.
        PointCloudError: The cloud is not a plausible object scan in metres (file named).
    """
    path = Path(path)
    cloud = read_ply(path)
    return check_scan(cloud, path.name)
