"""Scenes for the perception tests and the segmentation benchmark, and their ground truth.

Synthetic overhead frames are drawn analytically: a camera looks straight down at a table
plane with boxes standing on it (their tops only are seen), and the depth noise model of
``worlds`` corrupts the depth. For PyBullet worlds, :func:`true_labels` renders the camera's
segmentation mask; it is for scoring only and never reaches perception code.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as p
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from toolsmith.worlds.camera import (
    CameraFrame,
    CameraIntrinsics,
    RGBDCamera,
    depth_to_points,
    look_at,
)
from toolsmith.worlds.depth_noise import DepthNoise
from toolsmith.worlds.world import World

TABLE_Z_M = 0.6
SMALL = CameraIntrinsics.from_vertical_fov(width=320, height=240)


@dataclass(frozen=True)
class Block:
    """An axis-aligned box standing on the table: centre (x, y), half sizes, height (m)."""

    x: float
    y: float
    half_x: float
    half_y: float
    height: float


def overhead_frame(
    blocks: Sequence[Block],
    eye: tuple[float, float, float] = (0.55, 0.0, 1.4),
    noise: DepthNoise | None = None,
    seed: int = 0,
    intrinsics: CameraIntrinsics = SMALL,
) -> CameraFrame:
    """Return a frame of a camera at ``eye`` looking straight down at blocks on the table."""
    T = look_at(eye, (eye[0], eye[1], TABLE_Z_M), up=(1.0, 0.0, 0.0))
    K = intrinsics.K
    cols, rows = np.meshgrid(np.arange(intrinsics.width), np.arange(intrinsics.height))
    rays = np.stack([(cols - K[0, 2]) / K[0, 0], (rows - K[1, 2]) / K[1, 1]], axis=-1)
    depth = np.full(cols.shape, eye[2] - TABLE_Z_M)
    for block in blocks:
        # Looking straight down, the axial depth of a horizontal face is the height difference.
        top = eye[2] - (TABLE_Z_M + block.height)
        world = rays @ T[:2, :2].T * top + np.asarray(eye[:2])
        inside = (np.abs(world[..., 0] - block.x) <= block.half_x) & (
            np.abs(world[..., 1] - block.y) <= block.half_y
        )
        depth = np.where(inside, np.minimum(depth, top), depth)
    if noise is not None:
        depth = noise.apply(depth, K, np.random.default_rng(seed))
    rgb = np.full((*depth.shape, 3), 128, dtype=np.uint8)
    return CameraFrame(rgb, depth, K, T)


@dataclass(frozen=True)
class TrueLabels:
    """The noise-free view of a camera with each pixel's body.

    Attributes:
        mask: (H, W) int body id per pixel (-1 for background).
        points: (M, 3) float64 noise-free world points of the pixels with depth, m.
        bodies: (M,) int body id of each point.
    """

    mask: NDArray[np.int64]
    points: NDArray[np.float64]
    bodies: NDArray[np.int64]

    def label(self, points: NDArray[np.float64]) -> NDArray[np.int64]:
        """Return the body of the nearest noise-free point of each of ``points``."""
        _, nearest = cKDTree(self.points).query(points)
        return np.asarray(self.bodies[nearest], dtype=np.int64)

    def majority(self, points: NDArray[np.float64]) -> tuple[int, float]:
        """Return the most common body among ``points`` and its share of them."""
        values, counts = np.unique(self.label(points), return_counts=True)
        best = int(np.argmax(counts))
        return int(values[best]), float(counts[best] / counts.sum())

    def visible_pixels(self, body: int) -> int:
        """Return how many pixels with depth show ``body``."""
        return int(np.sum(self.bodies == body))

    def visible_centroid(self, body: int) -> NDArray[np.float64]:
        """Return the (3,) mean of the noise-free points of ``body`` (world frame, m)."""
        return np.asarray(self.points[self.bodies == body].mean(axis=0), dtype=np.float64)


def true_labels(world: World, camera: RGBDCamera | None = None) -> TrueLabels:
    """Render a camera of a world without noise, with PyBullet's segmentation mask."""
    camera = camera or world.camera
    k = camera.intrinsics
    view = np.diag([1.0, -1.0, -1.0, 1.0]) @ np.linalg.inv(camera.T_world_camera)
    _, _, _, _, segmentation = p.getCameraImage(
        k.width,
        k.height,
        viewMatrix=view.T.ravel().tolist(),
        projectionMatrix=k.gl_projection().T.ravel().tolist(),
        renderer=p.ER_TINY_RENDERER,
        physicsClientId=world.client_id,
    )
    mask = np.asarray(segmentation, dtype=np.int64).reshape(k.height, k.width)
    rgb, depth = camera.render()
    frame = CameraFrame(rgb, depth, k.K, camera.T_world_camera)
    return TrueLabels(mask, depth_to_points(frame), mask[frame.valid])
