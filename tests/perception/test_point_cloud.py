"""Frames to object points: the table plane, the height tests, merging views, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from toolsmith.perception.errors import PerceptionError, PointCloudError
from toolsmith.perception.point_cloud import (
    CloudConfig,
    as_points,
    extract_object_points,
    fit_table_plane,
    ransac_plane,
)
from toolsmith.perception.synthetic_scenes import TABLE_Z_M, Block, overhead_frame
from toolsmith.worlds.camera import CameraFrame
from toolsmith.worlds.depth_noise import DepthNoise

BOX = Block(x=0.5, y=0.05, half_x=0.04, half_y=0.03, height=0.03)
COIN = Block(x=0.62, y=-0.1, half_x=0.0125, half_y=0.0125, height=0.002)


def test_a_block_on_a_noisy_table_leaves_only_its_top() -> None:
    cloud = extract_object_points(overhead_frame([BOX], noise=DepthNoise(), seed=3))
    assert cloud.frames == 1
    np.testing.assert_allclose(cloud.plane.normal, (0, 0, 1), atol=np.sin(np.radians(0.3)))
    assert cloud.plane.height_m(np.array([0.3, -0.2, TABLE_Z_M])) == pytest.approx(0.0, abs=5e-4)
    points = cloud.points
    assert len(points) > 200
    assert np.all(np.abs(points[:, 0] - BOX.x) <= BOX.half_x + 0.01)
    assert np.all(np.abs(points[:, 1] - BOX.y) <= BOX.half_y + 0.01)
    heights = cloud.plane.height_m(points)
    assert np.all(heights > 0)
    # Pixels at the top's rim see the edge at a grazing angle: their noise is centimetres.
    assert np.mean(np.abs(heights - BOX.height) < 0.006) > 0.9
    assert cloud.colours.shape == points.shape
    assert np.all((cloud.colours >= 0) & (cloud.colours <= 1))


def test_the_voxel_grid_bounds_the_density() -> None:
    fine = extract_object_points(overhead_frame([BOX]), CloudConfig(voxel_size_m=0.002))
    coarse = extract_object_points(overhead_frame([BOX]), CloudConfig(voxel_size_m=0.01))
    assert len(coarse.points) < len(fine.points) / 4
    # A 8 x 6 cm top in 1 cm voxels: at most 9 x 7 cells.
    assert len(coarse.points) <= 63


def test_a_coin_below_the_noise_is_found_only_by_the_window_median() -> None:
    frame = overhead_frame([COIN], noise=DepthNoise(), seed=5)
    with_median = extract_object_points(frame)
    raw_only = extract_object_points(frame, CloudConfig(smoothing_px=1))
    on_coin = np.hypot(*(with_median.points[:, :2] - (COIN.x, COIN.y)).T) < 0.02
    assert on_coin.sum() >= 15
    assert on_coin.mean() > 0.9
    raw_on_coin = np.hypot(*(raw_only.points[:, :2] - (COIN.x, COIN.y)).T) < 0.02
    assert raw_on_coin.sum() < on_coin.sum() / 3


def test_an_empty_noisy_table_leaves_a_handful_of_points() -> None:
    # A pixel passes the narrow test by noise with two neighbours at about 3e-5: of 76 800
    # pixels a few survive, too few and too scattered to make a cluster.
    for seed in range(3):
        cloud = extract_object_points(overhead_frame([], noise=DepthNoise(), seed=seed))
        assert len(cloud.points) < 20
        assert cloud.workspace_points > 50_000
    noiseless = extract_object_points(overhead_frame([]))
    assert noiseless.points.shape == (0, 3)


def test_views_from_two_cameras_are_merged_in_the_world_frame() -> None:
    left = Block(0.4, 0.3, 0.03, 0.03, 0.04)
    right = Block(0.4, -0.3, 0.03, 0.03, 0.04)
    # Each camera sees only the block under it (0.35 m either side of its footprint centre).
    config = CloudConfig(workspace_min_m=(0.2, -0.45, 0.55), workspace_max_m=(0.6, 0.45, 1.0))
    frames = [
        overhead_frame([left, right], eye=(0.4, 0.3, 0.9)),
        overhead_frame([left, right], eye=(0.4, -0.3, 0.9)),
    ]
    alone = extract_object_points(frames[0], config)
    merged = extract_object_points(frames, config)
    assert merged.frames == 2
    assert np.all(alone.points[:, 1] > 0)
    assert (merged.points[:, 1] > 0).sum() > 100
    assert (merged.points[:, 1] < 0).sum() > 100


def test_points_above_the_height_limit_are_dropped() -> None:
    tall = Block(0.5, 0.0, 0.03, 0.03, 0.2)
    cloud = extract_object_points(overhead_frame([tall]), CloudConfig(max_height_m=0.1))
    assert len(cloud.points) == 0


def test_no_table_in_view_is_an_error() -> None:
    frame = overhead_frame([])
    blank = CameraFrame(
        frame.rgb, np.zeros_like(frame.depth), frame.intrinsics, frame.T_world_camera
    )
    with pytest.raises(PerceptionError, match="at least 3 points in the workspace"):
        extract_object_points(blank)
    with pytest.raises(PerceptionError, match="expected at least one frame"):
        extract_object_points([])


def test_ransac_finds_the_dominant_plane_among_clutter() -> None:
    rng = np.random.default_rng(4)
    xy = rng.uniform(-0.3, 0.3, (3000, 2))
    # A plane tilted 0.05 rad about x, with 1 mm noise, and a third as many points off it.
    z = 0.6 + 0.05 * xy[:, 1] + rng.normal(0.0, 0.001, 3000)
    clutter = rng.uniform([-0.3, -0.3, 0.62], [0.3, 0.3, 0.9], (1000, 3))
    points = np.vstack([np.column_stack([xy, z]), clutter])
    normal, offset = ransac_plane(points, 0.004, 200, seed=0)
    expected = np.array([0.0, -0.05, 1.0]) / np.linalg.norm([0.0, -0.05, 1.0])
    assert abs(abs(float(normal @ expected)) - 1.0) < 1e-3
    heights = np.abs(points @ normal + offset)
    assert (heights[:3000] <= 0.004).mean() > 0.95
    assert (heights[3000:] <= 0.004).mean() < 0.1


def test_the_plane_and_the_objects_are_the_same_on_every_call() -> None:
    frame = overhead_frame([BOX, COIN], noise=DepthNoise(), seed=8)
    first = extract_object_points(frame)
    for _ in range(8):
        again = extract_object_points(frame)
        assert np.array_equal(again.plane.normal, first.plane.normal)
        assert again.plane.offset_m == first.plane.offset_m
        assert np.array_equal(again.points, first.points)


def test_ransac_on_collinear_points_finds_no_plane() -> None:
    line = np.column_stack([np.linspace(0, 1, 50), np.zeros(50), np.zeros(50)])
    with pytest.raises(PerceptionError, match="collinear"):
        ransac_plane(line, 0.004, 20, seed=0)


def test_a_wall_is_not_a_table() -> None:
    rng = np.random.default_rng(0)
    wall = np.column_stack(
        [np.full(2000, 0.5), rng.uniform(-0.3, 0.3, 2000), rng.uniform(0.6, 0.9, 2000)]
    )
    with pytest.raises(PerceptionError, match=r"tilted 90\.0 deg"):
        fit_table_plane(wall, CloudConfig())


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"voxel_size_m": 0.0}, "voxel_size_m: expected > 0"),
        ({"smoothing_px": 4}, "smoothing_px: expected an odd number"),
        ({"min_height_m": 0.5}, r"min_height_m: expected in \[0, max_height_m\)"),
        ({"plane_iterations": 0}, "plane_iterations: expected >= 1"),
        ({"max_tilt_deg": 90.0}, r"max_tilt_deg: expected in \(0, 90\)"),
        ({"workspace_min_m": (0.0, 0.0, 2.0)}, "expected 3 numbers each with min < max"),
    ],
)
def test_bad_configs_name_the_field(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(PerceptionError, match=message):
        CloudConfig(**kwargs)  # type: ignore[arg-type]


def test_as_points_checks_shape_and_values() -> None:
    points = as_points([[0.0, 1.0, 2.0]])
    assert points.dtype == np.float64
    assert not points.flags.writeable
    with pytest.raises(PointCloudError, match=r"thing: expected shape \(N, 3\), got \(2, 2\)"):
        as_points(np.zeros((2, 2)), "thing")
    with pytest.raises(PointCloudError, match="expected finite values"):
        as_points([[0.0, np.nan, 0.0]])
    with pytest.raises(PointCloudError, match="at least 2 points, got 1"):
        as_points([[0.0, 0.0, 0.0]], min_count=2)
