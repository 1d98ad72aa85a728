"""The RGB-D camera: intrinsics, projection convention, metric depth, noise, back-projection."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pybullet as p
import pytest

from toolsmith.worlds.camera import (
    CameraFrame,
    CameraIntrinsics,
    RGBDCamera,
    depth_to_points,
    look_at,
)
from toolsmith.worlds.depth_noise import DepthNoise, incidence_angles_rad

SMALL = CameraIntrinsics.from_vertical_fov(58.0, width=160, height=120)


@pytest.fixture
def client() -> Iterator[int]:
    client_id = p.connect(p.DIRECT)
    yield client_id
    p.disconnect(physicsClientId=client_id)


def add_box(
    client_id: int, half: tuple[float, float, float], centre: tuple[float, float, float]
) -> int:
    shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client_id)
    visual = p.createVisualShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client_id)
    return p.createMultiBody(0.0, shape, visual, centre, physicsClientId=client_id)


def test_default_intrinsics_are_a_d435_like_camera() -> None:
    k = CameraIntrinsics()
    assert (k.width, k.height, k.cx, k.cy) == (640, 480, 319.5, 239.5)
    assert k.fx == k.fy == pytest.approx(240.0 / math.tan(math.radians(29.0)))
    assert k.fx == pytest.approx(432.97, abs=0.01)
    assert k.vertical_fov_deg == pytest.approx(58.0)
    assert (k.near_m, k.far_m) == (0.1, 3.0)
    assert CameraIntrinsics.from_vertical_fov() == k
    expected = np.array([[k.fx, 0.0, 319.5], [0.0, k.fy, 239.5], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(k.K, expected)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"width": 0}, "width: expected a positive int"),
        ({"fx": -1.0}, "fx, fy: expected > 0"),
        ({"cy": math.nan}, "cy: expected a finite number"),
        ({"near_m": 3.0, "far_m": 1.0}, "near_m, far_m: expected 0 < near < far"),
    ],
)
def test_bad_intrinsics_are_rejected(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        CameraIntrinsics(**kwargs)  # type: ignore[arg-type]


def test_projection_is_pybullets_shifted_by_half_a_pixel() -> None:
    k = CameraIntrinsics()
    ours = k.gl_projection()
    theirs = np.array(p.computeProjectionMatrixFOV(58.0, 640 / 480, 0.1, 3.0)).reshape(4, 4).T
    mask = np.ones((4, 4), dtype=bool)
    mask[0, 2] = mask[1, 2] = False
    np.testing.assert_allclose(ours[mask], theirs[mask], rtol=1e-6, atol=1e-9)
    assert ours[0, 2] == pytest.approx(1 / 640) and ours[1, 2] == pytest.approx(1 / 480)


def test_look_at_gives_an_opencv_frame() -> None:
    T = look_at((1.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    np.testing.assert_allclose(T[:3, 3], (1, 0, 1))
    np.testing.assert_allclose(T[:3, 2], np.array([-1, 0, -1]) / math.sqrt(2))
    assert T[2, 0] == pytest.approx(0.0)  # x (image right) is horizontal
    assert T[2, 1] < 0  # y (image down) points down in the world
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
    with pytest.raises(ValueError, match="up is parallel"):
        look_at((0, 0, 1), (0, 0, 0))


def test_pixels_sample_the_surface_at_their_centres(client: int) -> None:
    """A box under a downward camera covers exactly the pixels whose centre ray hits its top."""
    top_z, half = 0.2, (0.1, 0.06, 0.1)
    centre = (0.013, -0.008)
    add_box(client, half, (*centre, top_z - half[2]))
    camera = RGBDCamera.looking_at(
        client, (0, 0, 1), (0, 0, 0), SMALL, DepthNoise.none(), up=(1, 0, 0)
    )
    frame = camera.capture()
    T_camera_world = np.linalg.inv(frame.T_world_camera)
    z_cam = 1.0 - top_z
    u, v = np.meshgrid(np.arange(SMALL.width), np.arange(SMALL.height))
    rays = np.stack(
        [
            (u - SMALL.cx) / SMALL.fx * z_cam,
            (v - SMALL.cy) / SMALL.fy * z_cam,
            np.full(u.shape, z_cam),
        ],
        -1,
    )
    world = rays @ frame.T_world_camera[:3, :3].T + frame.T_world_camera[:3, 3]
    margin = 0.02 * z_cam / SMALL.fx  # 0.02 px
    dx, dy = (
        np.abs(world[..., 0] - centre[0]) - half[0],
        np.abs(world[..., 1] - centre[1]) - half[1],
    )
    inside, outside = (dx < -margin) & (dy < -margin), (dx > margin) | (dy > margin)
    assert inside.sum() > 300 and T_camera_world.shape == (4, 4)
    np.testing.assert_allclose(frame.depth[inside], z_cam, atol=1e-5)
    assert np.all(frame.depth[outside] == 0.0)


def test_points_of_a_box_lie_on_its_top_face_within_noise(client: int) -> None:
    add_box(client, (2.0, 2.0, 0.05), (0.0, 0.0, -0.05))  # floor with its top at z = 0
    add_box(client, (0.05, 0.04, 0.03), (0.0, 0.0, 0.03))
    camera = RGBDCamera.looking_at(client, (0.6, 0.0, 0.7), (0.0, 0.0, 0.0), seed=3)
    frame = camera.capture()
    points = depth_to_points(frame)
    on_top = (np.abs(points[:, 0]) < 0.04) & (np.abs(points[:, 1]) < 0.03) & (points[:, 2] > 0.03)
    top = points[on_top]
    sigma = DepthNoise().sigma_m(np.array([0.9]))[0]
    assert len(top) > 300
    assert np.mean(top[:, 2]) == pytest.approx(0.06, abs=0.001)
    assert 0.5 * sigma < np.std(top[:, 2]) < 2.0 * sigma
    floor = points[np.hypot(points[:, 0], points[:, 1]) > 0.15]
    assert np.median(np.abs(floor[:, 2])) < 0.003
    # A partial view: the face turned away from the camera (x = -0.05) is not seen.
    back = (
        (points[:, 0] < -0.045)
        & (np.abs(points[:, 1]) < 0.03)
        & (points[:, 2] > 0.01)
        & (points[:, 2] < 0.05)
    )
    assert not back.any()


def test_capture_is_seeded_and_arrays_are_read_only(client: int) -> None:
    add_box(client, (0.3, 0.3, 0.05), (0.0, 0.0, 0.0))
    frames = [
        RGBDCamera.looking_at(client, (0.5, 0.2, 0.8), (0, 0, 0), SMALL, seed=seed).capture()
        for seed in (1, 1, 2)
    ]
    np.testing.assert_array_equal(frames[0].depth, frames[1].depth)
    assert not np.array_equal(frames[0].depth, frames[2].depth)
    assert frames[0].rgb.shape == (120, 160, 3) and frames[0].rgb.dtype == np.uint8
    with pytest.raises(ValueError):
        frames[0].depth[0, 0] = 1.0


def test_camera_frame_checks_its_arrays() -> None:
    rgb, depth = np.zeros((4, 5, 3), np.uint8), np.zeros((4, 5))
    frame = CameraFrame(rgb, depth, np.eye(3), np.eye(4))
    assert not frame.valid.any()
    with pytest.raises(ValueError, match="depth: expected float64"):
        CameraFrame(rgb, depth.astype(np.float32), np.eye(3), np.eye(4))
    with pytest.raises(ValueError, match=r"depth: expected shape \(4, 5\)"):
        CameraFrame(rgb, np.zeros((5, 4)), np.eye(3), np.eye(4))
    with pytest.raises(ValueError, match="T_world_camera: expected a rigid transform"):
        CameraFrame(rgb, depth, np.eye(3), 2 * np.eye(4))


def test_axial_noise_follows_nguyen_et_al() -> None:
    noise = DepthNoise()
    np.testing.assert_allclose(noise.sigma_m(np.array([0.4, 1.4])), [0.0012, 0.0031])
    theta = np.radians(60.0)
    expected = 0.0012 + 0.0019 * 0.36 + 0.0001 / 1.0 * theta**2 / (np.pi / 2 - theta) ** 2
    assert noise.sigma_m(np.array([1.0]), np.array([theta]))[0] == pytest.approx(expected)


def test_noise_quantises_drops_and_spares_nothing_when_off() -> None:
    depth = np.full((60, 80), 1.0)
    depth[:, :5] = 0.0
    K = SMALL.K
    rng = np.random.default_rng(0)
    np.testing.assert_array_equal(DepthNoise.none().apply(depth, K, rng), depth)
    noisy = DepthNoise(dropout_rate=0.1).apply(depth, K, rng)
    valid = noisy > 0
    np.testing.assert_allclose(noisy[valid] * 1000, np.round(noisy[valid] * 1000), atol=1e-9)
    assert not valid[:, :6].any()  # no depth, and the pixels next to a hole
    assert 0.85 < valid[:, 6:].mean() < 0.95
    with pytest.raises(ValueError, match="dropout_rate: expected at most 1"):
        DepthNoise(dropout_rate=2.0)


def test_grazing_surfaces_drop_out() -> None:
    """A plane seen at 85 degrees from its normal returns nothing; at 30 degrees it does."""
    K = SMALL.K
    u = np.arange(SMALL.width, dtype=np.float64)[None, :].repeat(SMALL.height, 0)
    for angle_deg, kept in ((30.0, True), (85.0, False)):
        # A plane through (0, 0, 1) whose normal is tilted about the camera's y axis.
        slope = math.tan(math.radians(angle_deg))
        depth = 1.0 / (1.0 + slope * (u - K[0, 2]) / K[0, 0])
        depth[(depth <= 0) | (depth > 3)] = 0.0
        angles = incidence_angles_rad(depth, K)
        centre = angles[60, 80]
        assert centre == pytest.approx(math.radians(angle_deg), abs=math.radians(1.0))
        noisy = DepthNoise().apply(depth, K, np.random.default_rng(1))
        window = noisy[40:80, 74:86]
        assert (window > 0).mean() > 0.9 if kept else not window.any()
