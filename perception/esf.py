"""Ensemble of Shape Functions (ESF), the 640-value global shape descriptor of a point cloud.

Wohlkinger & Vincze (2011), computed the way PCL's ``pcl::ESFEstimation`` computes it:

1. The cloud is centred on its centroid and scaled so that the farthest point lies at 32, the
   half-width of a 64^3 voxel grid; a voxel (and its 26 neighbours) is occupied when a point
   falls in it. A coordinate ``c`` maps to voxel ``floor(c) + 32`` when negative, else
   ``ceil(c) + 31``.
2. 20000 random triangles of three distinct points are drawn; triangles whose squared area
   (Heron's product, in grid units) is at most 0.001 are drawn again.
3. Each side is walked voxel by voxel with 3-D Bresenham from the first to (not including) the
   second end point. A side is *in* when at most one of its voxels is free, else *out* when at
   most 7 are occupied, else *mixed*, with ratio occupied / walked.
4. A triangle is *out* when its three sides hold at most 21 occupied voxels in all, else *in*
   when fewer than 4 of its voxels are free, else *mixed*.
5. Histograms of 64 bins, a value ``v`` in ``[0, 1]`` going to bin ``round(63 v)``: A3, the three
   angles folded into [0, pi/2] (each weighted by the voxel count of the opposite side / 32),
   and D3, the square root of the area over its maximum, both split by the triangle's class;
   D2, the side lengths over their maximum, split by the side's class; and the mixed sides'
   ratios.

The output is the ten histograms in the order of :data:`ESF_BLOCKS`, scaled by PCL's weights
(:data:`BLOCK_WEIGHTS`) and divided by their total, so the 640 values sum to 1. Sampling uses a
seeded :class:`numpy.random.Generator`, so the descriptor is deterministic per seed; it differs
from a PCL run (seeded by the clock) by sampling noise and by two details: the arithmetic is
float64 where PCL's is float32, and a nearly collinear triangle whose float32 angle PCL finds
undefined (``acos`` of a cosine above 1) and redraws is kept here, its cosine clipped to 1.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from toolsmith.perception.errors import PointCloudError

BINS = 64
"""Bins in each of the ten histograms."""

GRID_SIZE = 64
"""Voxels along each axis of the occupancy grid."""

GRID_HALF = GRID_SIZE // 2
"""Radius, in voxels, of the sphere the cloud is scaled into."""

SAMPLES = 20000
"""Triangles sampled per cloud (PCL's fixed count)."""

ESF_BLOCKS: tuple[str, ...] = (
    "a3_in",
    "a3_out",
    "a3_mix",
    "d3_in",
    "d3_out",
    "d3_mix",
    "d2_in",
    "d2_out",
    "d2_mix",
    "d2_ratio",
)
"""The ten 64-bin histograms of the descriptor, in output order."""

ESF_LENGTH = BINS * len(ESF_BLOCKS)
"""Length of the descriptor: 640."""

BLOCK_WEIGHTS: NDArray[np.float64] = np.array([0.5, 0.5, 0.5, 0.5, 0.5, 1.0, 0.5, 2.0, 2.0, 1.0])
"""Factor of each block before the whole is normalised (PCL's weights and extra halvings)."""

_MIN_HERON = 0.001
"""Triangles with Heron's product (squared area, grid units) at or below this are redrawn."""

_MAX_DRAW_ROUNDS = 64
"""Rounds of rejection sampling before a cloud is declared degenerate."""

_MAX_DRAW_FACTOR = 8
"""At most this many times ``samples`` triangles are drawn in one round, or in all when none
has an area."""

_CHUNK_STEPS = 8
"""Lines are walked in groups whose lengths differ by at most this many voxels."""

_IN, _OUT, _MIX = 0, 1, 2
"""Classes of a side or triangle: inside the occupied voxels, outside, or mixed."""

_SIDES = ((0, 1), (0, 2), (1, 2))
"""Vertex pairs of a triangle's sides, in PCL's order."""


class _Triangles(NamedTuple):
    """The sampled triangles of one cloud.

    Attributes:
        lengths: (3, S) side lengths in grid units, sides in :data:`_SIDES` order.
        angle_bins: (3, S) bins of the folded angles at vertex 0, vertex 2 and vertex 1; each
            angle is opposite side 2, side 0 and side 1 respectively.
        area_root: (S,) square root of the area, grid units.
    """

    lengths: NDArray[np.float64]
    angle_bins: NDArray[np.int64]
    area_root: NDArray[np.float64]


def esf_descriptor(
    points: NDArray[np.float64],
    seed: int | np.random.Generator = 0,
    samples: int = SAMPLES,
) -> NDArray[np.float64]:
    """The ESF descriptor of a point cloud.

    Args:
        points: (N, 3) float64 positions (any unit and frame: the descriptor is invariant to
            translation, rotation and uniform scale up to sampling noise), N >= 3, finite.
        seed: Seed of the triangle sampling, or a generator to draw from.
        samples: Triangles to sample (PCL uses 20000).

    Returns:
        (640,) float64, non-negative, summing to 1; blocks in :data:`ESF_BLOCKS` order.

    Raises:
        PointCloudError: The points are not (N, 3) finite with N >= 3, are all in one place, or
            are so nearly collinear that no triangle with an area can be drawn.
    """
    if samples < 1:
        raise PointCloudError(f"ESF needs samples >= 1, got {samples}")
    grid = _grid_coordinates(points)
    voxels = voxel_indices(grid)
    occupied = _occupancy(voxels)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    corners = _sample_triangles(grid, rng, samples)
    triangles = _triangle_shape(grid, corners)
    starts = np.concatenate([voxels[corners[:, a]] for a, _ in _SIDES])
    ends = np.concatenate([voxels[corners[:, b]] for _, b in _SIDES])
    inside, walked = trace_lines(occupied, starts, ends)
    return _histograms(triangles, inside.reshape(3, -1), walked.reshape(3, -1))


def esf_descriptors(
    clouds: Sequence[NDArray[np.float64]],
    seed: int | np.random.Generator = 0,
    samples: int = SAMPLES,
) -> NDArray[np.float64]:
    """ESF descriptors of several clouds, drawn one after another from one generator.

    Args:
        clouds: Each an (N_i, 3) float64 array, as for :func:`esf_descriptor`.
        seed: Seed of the generator, or the generator, shared by the clouds in order.
        samples: Triangles sampled per cloud.

    Returns:
        (len(clouds), 640) float64, one descriptor a row.

    Raises:
        PointCloudError: A cloud is unusable (the message names its index).
    """
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    rows = np.empty((len(clouds), ESF_LENGTH), dtype=np.float64)
    for i, cloud in enumerate(clouds):
        try:
            rows[i] = esf_descriptor(cloud, rng, samples)
        except PointCloudError as error:
            raise PointCloudError(f"cloud {i}: {error}") from error
    return rows


def _grid_coordinates(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Points centred on their centroid and scaled so the farthest lies at ``GRID_HALF``."""
    cloud = np.asarray(points, dtype=np.float64)
    if cloud.ndim != 2 or cloud.shape[1] != 3 or cloud.shape[0] < 3:
        raise PointCloudError(f"ESF needs an (N, 3) array with N >= 3, got shape {cloud.shape}")
    if not np.isfinite(cloud).all():
        raise PointCloudError("ESF needs finite points")
    centred = cloud - cloud.mean(axis=0)
    radius = float(np.sqrt(np.einsum("ij,ij->i", centred, centred).max()))
    if radius <= 0.0:
        raise PointCloudError("ESF needs points in more than one place")
    return centred * (GRID_HALF / radius)


def voxel_indices(grid: NDArray[np.float64]) -> NDArray[np.int64]:
    """Voxel of each grid coordinate, PCL's way: ``floor(c) + 32`` below 0, ``ceil(c) + 31`` else.

    Args:
        grid: (N, 3) coordinates in grid units, within [-32, 32].

    Returns:
        (N, 3) int64 voxel indices, clipped to [0, 63].
    """
    index = np.where(grid < 0.0, np.floor(grid) + GRID_HALF, np.ceil(grid) + GRID_HALF - 1)
    return np.clip(index, 0, GRID_SIZE - 1).astype(np.int64)


def _occupancy(voxels: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Flat (64^3,) occupancy of the grid: each point's voxel and its 26 neighbours, x slowest."""
    padded = np.zeros((GRID_SIZE + 2,) * 3, dtype=bool)
    for dx in range(3):
        for dy in range(3):
            for dz in range(3):
                padded[voxels[:, 0] + dx, voxels[:, 1] + dy, voxels[:, 2] + dz] = True
    return np.ascontiguousarray(padded[1:-1, 1:-1, 1:-1]).reshape(-1)


def _sample_triangles(
    grid: NDArray[np.float64], rng: np.random.Generator, samples: int
) -> NDArray[np.int64]:
    """(samples, 3) point indices of triangles with distinct corners and non-negligible area."""
    count = grid.shape[0]
    kept: list[NDArray[np.int64]] = []
    have = drawn = 0
    rate = 1.0
    for _ in range(_MAX_DRAW_ROUNDS):
        draw = min(int((samples - have) / rate * 1.1) + 16, _MAX_DRAW_FACTOR * samples)
        drawn += draw
        corners = rng.integers(0, count, size=(draw, 3))
        distinct = (
            (corners[:, 0] != corners[:, 1])
            & (corners[:, 0] != corners[:, 2])
            & (corners[:, 1] != corners[:, 2])
        )
        corners = corners[distinct]
        good = corners[_heron(grid, corners) > _MIN_HERON]
        rate = max(len(good) / draw, 1e-4)
        kept.append(good)
        have += len(good)
        if have >= samples:
            return np.concatenate(kept)[:samples]
        if have == 0 and drawn >= _MAX_DRAW_FACTOR * samples:
            break
    raise PointCloudError(
        f"ESF drew only {have} of {samples} triangles with an area: the points are (nearly) "
        "collinear or too few distinct"
    )


def _heron(grid: NDArray[np.float64], corners: NDArray[np.int64]) -> NDArray[np.float64]:
    """Heron's product s(s-a)(s-b)(s-c), the squared area, of each triangle."""
    a, b, c = _side_lengths(grid, corners)
    s = (a + b + c) * 0.5
    return np.asarray(s * (s - a) * (s - b) * (s - c), dtype=np.float64)


def _side_lengths(grid: NDArray[np.float64], corners: NDArray[np.int64]) -> NDArray[np.float64]:
    """(3, S) lengths of the sides in :data:`_SIDES` order."""
    return np.stack(
        [np.linalg.norm(grid[corners[:, j]] - grid[corners[:, i]], axis=1) for i, j in _SIDES]
    )


def _triangle_shape(grid: NDArray[np.float64], corners: NDArray[np.int64]) -> _Triangles:
    """Side lengths, folded-angle bins and root area of the sampled triangles."""
    p0, p1, p2 = (grid[corners[:, k]] for k in range(3))
    lengths = _side_lengths(grid, corners)
    s = lengths.sum(axis=0) * 0.5
    heron = s * (s - lengths[0]) * (s - lengths[1]) * (s - lengths[2])
    e01, e02, e21 = p1 - p0, p2 - p0, p1 - p2
    pairs = ((e01, e02, 0, 1), (e21, e02, 2, 1), (e21, e01, 2, 0))
    bins = []
    for u, v, lu, lv in pairs:
        cosine = np.abs(np.einsum("ij,ij->i", u, v)) / (lengths[lu] * lengths[lv])
        angle = np.arccos(np.clip(cosine, 0.0, 1.0)) / (np.pi / 2)
        bins.append(_bin(angle))
    return _Triangles(lengths, np.stack(bins), np.sqrt(np.sqrt(np.maximum(heron, 0.0))))


def _bin(fraction: NDArray[np.float64]) -> NDArray[np.int64]:
    """Bin of values in [0, 1]: ``round(63 v)`` with halves rounded up, as C's ``round``."""
    return np.clip(np.floor(fraction * (BINS - 1) + 0.5), 0, BINS - 1).astype(np.int64)


def trace_lines(
    occupied: NDArray[np.bool_], starts: NDArray[np.int64], ends: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Walk 3-D Bresenham lines through the grid and count the occupied voxels on each.

    A line from ``s`` to ``t`` with ``L = max |t - s|`` visits ``max(L, 1)`` voxels: the start
    and each step along the dominant axis short of the end. On axis ``a`` with
    ``m = |t_a - s_a|`` the offset after ``k`` steps is ``ceil((2 m k - L) / (2 L))``, the closed
    form of the Bresenham error recursion (ties between dominant axes give the same walk).

    Args:
        occupied: Flat (64^3,) occupancy, x slowest.
        starts: (M, 3) start voxels, each index in [0, 63].
        ends: (M, 3) end voxels, each index in [0, 63].

    Returns:
        (occupied voxels, voxels walked), each (M,) int64.
    """
    first = np.asarray(starts, dtype=np.int32)
    delta = np.asarray(ends, dtype=np.int32) - first
    span = np.abs(delta)
    walked = np.maximum(np.maximum(np.maximum(span[:, 0], span[:, 1]), span[:, 2]), 1)
    start_flat = (first[:, 0] * GRID_SIZE + first[:, 1]) * GRID_SIZE + first[:, 2]
    step_flat = np.sign(delta) * _STRIDES
    table_row = (walked[:, None] * GRID_SIZE + span).astype(np.int32)
    # Lines of similar length are walked together, so little of the work is padding.
    group = ((walked - 1) // _CHUNK_STEPS).astype(np.uint8)
    order = np.argsort(group, kind="stable")
    bounds = np.searchsorted(group[order], np.arange(len(_BRESENHAM) + 1), "left")
    inside = np.zeros(len(walked), dtype=np.int64)
    for chunk, (lo, hi) in enumerate(itertools.pairwise(bounds)):
        if hi > lo:
            rows = order[lo:hi]
            inside[rows] = _count_inside(
                occupied,
                _BRESENHAM[chunk],
                start_flat[rows],
                table_row[rows],
                step_flat[rows],
                walked[rows],
            )
    return inside, walked.astype(np.int64)


def _count_inside(
    occupied: NDArray[np.bool_],
    table: NDArray[np.int16],
    start_flat: NDArray[np.int32],
    table_row: NDArray[np.int32],
    step_flat: NDArray[np.int32],
    walked: NDArray[np.int32],
) -> NDArray[np.int64]:
    """Occupied voxels on lines no longer than the table is wide.

    Args:
        occupied: Flat (64^3,) occupancy.
        table: (64 * 64, steps) Bresenham offsets, row ``L * 64 + m``.
        start_flat: (M,) flat start voxels.
        table_row: (M, 3) table row of each axis.
        step_flat: (M, 3) signed flat stride of each axis.
        walked: (M,) voxels each line walks (at most ``steps``).

    Steps past a line's end repeat its last voxel (the table clamps them) and are taken off.
    """
    offsets = np.take(table, table_row, axis=0)
    # In place, so each step allocates one (M, steps) array instead of five.
    flat = np.multiply(offsets[:, 0], step_flat[:, :1], dtype=np.int32)
    term = np.empty_like(flat)
    for axis in (1, 2):
        np.multiply(offsets[:, axis], step_flat[:, axis : axis + 1], out=term)
        flat += term
    flat += start_flat[:, None]
    hits = occupied.take(flat)
    last = hits[np.arange(len(walked)), walked - 1]
    counted = np.count_nonzero(hits, axis=1)
    return (counted - (table.shape[1] - walked) * last).astype(np.int64)


def _bresenham_tables() -> tuple[NDArray[np.int16], ...]:
    """Bresenham offsets ``ceil((2 m k - L) / (2 L))`` with ``k`` clamped to ``L - 1``.

    One table per group of line lengths, ``_CHUNK_STEPS`` steps wider than the last; row
    ``L * 64 + m`` holds the offsets of an axis with span ``m <= L`` on a line of dominant
    span ``L`` (row 0 stands for L = 1), one column a step. Exact integer arithmetic.
    """
    length = np.maximum(np.arange(GRID_SIZE), 1)[:, None, None]
    span = np.arange(GRID_SIZE)[None, :, None]
    step = np.minimum(np.arange(GRID_SIZE)[None, None, :], length - 1)
    full = ((2 * span * step + length - 1) // (2 * length)).astype(np.int16)
    full = full.reshape(GRID_SIZE * GRID_SIZE, GRID_SIZE)
    widths = range(_CHUNK_STEPS, GRID_SIZE + 1, _CHUNK_STEPS)
    return tuple(np.ascontiguousarray(full[:, :width]) for width in widths)


_BRESENHAM = _bresenham_tables()
"""Bresenham offset tables by line-length group (see :func:`_bresenham_tables`)."""

_STRIDES = np.array([GRID_SIZE * GRID_SIZE, GRID_SIZE, 1], dtype=np.int32)
"""Flat-index stride of the x, y and z axes."""


def _histograms(
    triangles: _Triangles, inside: NDArray[np.int64], walked: NDArray[np.int64]
) -> NDArray[np.float64]:
    """The ten weighted, normalised histograms from the triangles and their sides' walks.

    Args:
        triangles: The sampled triangles.
        inside: (3, S) occupied voxels of each side.
        walked: (3, S) voxels walked on each side.
    """
    side_class = np.where(inside >= walked - 1, _IN, np.where(inside <= 7, _OUT, _MIX))
    total_in = inside.sum(axis=0)
    free = walked.sum(axis=0) - total_in
    tri_class = np.where(total_in <= 21, _OUT, np.where(free < 4, _IN, _MIX))
    # The angle at vertex 0 is weighted by side 2, at vertex 2 by side 0, at vertex 1 by side 1.
    angle_weight = walked[[2, 0, 1]] / 32.0
    area_bins = _bin(triangles.area_root / triangles.area_root.max())
    length_bins = _bin(triangles.lengths / triangles.lengths.max())
    blocks = []
    for cls in (_IN, _OUT, _MIX):
        chosen = np.broadcast_to(tri_class == cls, angle_weight.shape)
        blocks.append(_count(triangles.angle_bins[chosen], angle_weight[chosen]))
    blocks += [_count(area_bins[tri_class == cls]) for cls in (_IN, _OUT, _MIX)]
    blocks += [_count(length_bins[side_class == cls]) for cls in (_IN, _OUT, _MIX)]
    mixed = side_class == _MIX
    blocks.append(_count(_bin(inside[mixed] / walked[mixed])))
    hist = np.concatenate(blocks) * np.repeat(BLOCK_WEIGHTS, BINS)
    return np.asarray(hist / hist.sum(), dtype=np.float64)


def _count(
    bins: NDArray[np.int64], weights: NDArray[np.float64] | None = None
) -> NDArray[np.float64]:
    """A 64-bin histogram of bin indices, optionally weighted."""
    return np.bincount(bins, weights=weights, minlength=BINS).astype(np.float64)
