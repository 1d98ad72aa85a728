"""A fixed RGB-D camera rendered by PyBullet's TINY renderer, with metric, noisy depth.

Camera frame convention (OpenCV): x points right in the image, y down, z forward along the
optical axis. A pixel (u, v) is column u, row v, and its centre has those integer coordinates, so
a point (x, y, z) in the camera frame projects to ``u = fx * x / z + cx``, ``v = fy * y / z + cy``.
Depth is the axial distance z in metres (not the length of the ray), 0.0 where there is no
return. ``T_world_camera`` maps camera coordinates to world coordinates.

Only what the camera sees is measured: PyBullet's z-buffer keeps the nearest surface, so back
faces and occluded objects are absent and every object comes as a partial view. The depth noise
model is :class:`worlds.depth_noise.DepthNoise`.

Default intrinsics: 640 x 480 pixels with a 58 degree vertical field of view (the vertical field
of an Intel RealSense D435 depth stream; 4:3 pixels give 72.9 degrees horizontally), square pixels
``fx = fy = 432.97`` px, principal point at the image centre (319.5, 239.5), clipping planes at
0.1 m (the sensor's minimum range) and 3 m (the end of its useful range).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from toolsmith.worlds.depth_noise import DepthNoise

DEFAULT_VERTICAL_FOV_DEG = 58.0
"""Vertical field of view of the default camera (RealSense D435 depth stream), degrees."""

_GL_FROM_CV = np.diag([1.0, -1.0, -1.0, 1.0])
"""OpenGL camera axes (x right, y up, z backward) from OpenCV ones (x right, y down, z forward)."""


def _focal_px(height: int, vertical_fov_deg: float) -> float:
    """Return the focal length in pixels that spans ``height`` pixels with the given field."""
    return height / (2.0 * math.tan(math.radians(vertical_fov_deg) / 2.0))


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics and clipping range; the defaults describe a RealSense D435-like camera.

    Attributes:
        width: Image width in pixels.
        height: Image height in pixels.
        fx: Horizontal focal length in pixels.
        fy: Vertical focal length in pixels.
        cx: Principal point column in pixels (pixel centres at integers).
        cy: Principal point row in pixels.
        near_m: Nearest measurable depth (m); nearer surfaces are clipped away.
        far_m: Farthest measurable depth (m); beyond it there is no return.
    """

    width: int = 640
    height: int = 480
    fx: float = _focal_px(480, DEFAULT_VERTICAL_FOV_DEG)
    fy: float = _focal_px(480, DEFAULT_VERTICAL_FOV_DEG)
    cx: float = 319.5
    cy: float = 239.5
    near_m: float = 0.1
    far_m: float = 3.0

    def __post_init__(self) -> None:
        """Check sizes, focal lengths and the clipping range."""
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
                raise ValueError(
                    f"CameraIntrinsics: {name}: expected a positive int, got {value!r}"
                )
        for name in ("fx", "fy", "cx", "cy", "near_m", "far_m"):
            value = getattr(self, name)
            if not isinstance(value, int | float) or not math.isfinite(value):
                raise ValueError(
                    f"CameraIntrinsics: {name}: expected a finite number, got {value!r}"
                )
        if self.fx <= 0 or self.fy <= 0:
            raise ValueError(f"CameraIntrinsics: fx, fy: expected > 0, got {self.fx}, {self.fy}")
        if not 0 < self.near_m < self.far_m:
            raise ValueError(
                f"CameraIntrinsics: near_m, far_m: expected 0 < near < far, "
                f"got {self.near_m}, {self.far_m}"
            )

    @classmethod
    def from_vertical_fov(
        cls,
        vertical_fov_deg: float = DEFAULT_VERTICAL_FOV_DEG,
        width: int = 640,
        height: int = 480,
        near_m: float = 0.1,
        far_m: float = 3.0,
    ) -> CameraIntrinsics:
        """Return centred intrinsics with square pixels and the given vertical field of view.

        Raises:
            ValueError: The field of view is not in (0, 180) degrees, or another value is bad.
        """
        if not 0 < vertical_fov_deg < 180:
            raise ValueError(
                f"CameraIntrinsics: vertical_fov_deg: expected in (0, 180), got {vertical_fov_deg}"
            )
        focal = _focal_px(height, vertical_fov_deg)
        return cls(width, height, focal, focal, (width - 1) / 2, (height - 1) / 2, near_m, far_m)

    @property
    def K(self) -> NDArray[np.float64]:
        """The (3, 3) float64 pinhole matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``, pixels."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def vertical_fov_deg(self) -> float:
        """The vertical field of view in degrees."""
        return math.degrees(2.0 * math.atan(self.height / (2.0 * self.fy)))

    def gl_projection(self) -> NDArray[np.float64]:
        """Return the (4, 4) OpenGL projection matrix that renders exactly these intrinsics.

        PyBullet's TINY renderer samples pixel column i at window x = i and returns the rows
        flipped (row r at window y = H - 1 - r), so NDC x = -1 is u = 0 and NDC y = -1 is
        v = H - 1. With this matrix each pixel's value is the surface at its centre (u, v),
        checked to 0.02 px in tests/worlds/test_camera.py.
        """
        n, f = self.near_m, self.far_m
        return np.array(
            [
                [2 * self.fx / self.width, 0.0, 1 - 2 * self.cx / self.width, 0.0],
                [0.0, 2 * self.fy / self.height, 2 * (self.cy + 1) / self.height - 1, 0.0],
                [0.0, 0.0, -(f + n) / (f - n), -2 * f * n / (f - n)],
                [0.0, 0.0, -1.0, 0.0],
            ]
        )


def _read_only_copy(
    value: NDArray[np.generic], dtype: type, shape: tuple[int, ...], what: str
) -> NDArray[np.generic]:
    """Return a read-only copy of an array after checking its dtype and shape (-1: any size)."""
    if not isinstance(value, np.ndarray) or value.dtype != dtype:
        got = getattr(value, "dtype", type(value).__name__)
        raise ValueError(f"CameraFrame: {what}: expected {np.dtype(dtype)}, got {got}")
    if value.ndim != len(shape) or any(
        s not in (-1, a) for s, a in zip(shape, value.shape, strict=True)
    ):
        raise ValueError(f"CameraFrame: {what}: expected shape {shape}, got {value.shape}")
    copy = value.copy()
    copy.setflags(write=False)
    return copy


@dataclass(frozen=True)
class CameraFrame:
    """One RGB-D capture; the arrays are read-only copies.

    Attributes:
        rgb: (H, W, 3) uint8 colour image, row 0 at the top.
        depth: (H, W) float64 axial depth in m in the camera frame, 0.0 where there is no return.
        intrinsics: (3, 3) float64 pinhole matrix K, pixels.
        T_world_camera: (4, 4) float64 rigid transform from the (OpenCV) camera frame to the
            world frame, m.
    """

    rgb: NDArray[np.uint8]
    depth: NDArray[np.float64]
    intrinsics: NDArray[np.float64]
    T_world_camera: NDArray[np.float64]

    def __post_init__(self) -> None:
        """Check dtypes and shapes, that the images agree and the pose is rigid; copy read-only."""
        checks = (
            ("rgb", np.uint8, (-1, -1, 3)),
            ("depth", np.float64, getattr(self.rgb, "shape", (-1, -1, 3))[:2]),
            ("intrinsics", np.float64, (3, 3)),
            ("T_world_camera", np.float64, (4, 4)),
        )
        for name, dtype, shape in checks:
            object.__setattr__(self, name, _read_only_copy(getattr(self, name), dtype, shape, name))
        rotation = self.T_world_camera[:3, :3]
        rigid = np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-6)
        if not rigid or not np.allclose(self.T_world_camera[3], (0, 0, 0, 1)):
            raise ValueError("CameraFrame: T_world_camera: expected a rigid transform")

    @property
    def valid(self) -> NDArray[np.bool_]:
        """(H, W) bool mask of the pixels with a depth return."""
        return np.asarray(np.isfinite(self.depth) & (self.depth > 0))


def look_at(
    eye: Sequence[float], target: Sequence[float], up: Sequence[float] = (0.0, 0.0, 1.0)
) -> NDArray[np.float64]:
    """Return ``T_world_camera`` (4, 4) of a camera at ``eye`` looking at ``target``.

    Args:
        eye: Camera position, world frame, m.
        target: The point on the optical axis, world frame, m.
        up: World direction that appears up in the image (roughly; it must not be parallel to
            the viewing direction).

    Raises:
        ValueError: ``eye`` equals ``target`` or ``up`` is parallel to the viewing direction.
    """
    eye_v, target_v = np.asarray(eye, dtype=np.float64), np.asarray(target, dtype=np.float64)
    forward = target_v - eye_v
    if np.linalg.norm(forward) < 1e-9:
        raise ValueError("look_at: eye and target coincide")
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.asarray(up, dtype=np.float64))
    if np.linalg.norm(right) < 1e-9:
        raise ValueError("look_at: up is parallel to the viewing direction")
    right /= np.linalg.norm(right)
    transform = np.eye(4)
    transform[:3, :3] = np.column_stack([right, np.cross(forward, right), forward])
    transform[:3, 3] = eye_v
    return transform


@dataclass(eq=False)
class RGBDCamera:
    """A camera fixed in the world of one PyBullet client.

    Args:
        client_id: The PyBullet physics client.
        T_world_camera: (4, 4) float64 camera pose (OpenCV camera frame to world), m.
        intrinsics: Image size, focal lengths, principal point and clipping range.
        noise: The depth noise model; ``DepthNoise.none()`` for ideal depth.
        seed: Seed of the noise generator; captures in the same order repeat exactly.
    """

    client_id: int
    T_world_camera: NDArray[np.float64]
    intrinsics: CameraIntrinsics = field(default_factory=CameraIntrinsics)
    noise: DepthNoise = field(default_factory=DepthNoise)
    seed: int = 0

    def __post_init__(self) -> None:
        """Copy the pose and start the noise generator."""
        self.T_world_camera = np.array(self.T_world_camera, dtype=np.float64)
        if self.T_world_camera.shape != (4, 4):
            raise ValueError(
                f"RGBDCamera: T_world_camera: expected (4, 4), got {self.T_world_camera.shape}"
            )
        self._rng = np.random.default_rng(self.seed)

    @classmethod
    def looking_at(
        cls,
        client_id: int,
        eye: Sequence[float],
        target: Sequence[float],
        intrinsics: CameraIntrinsics | None = None,
        noise: DepthNoise | None = None,
        seed: int = 0,
        up: Sequence[float] = (0.0, 0.0, 1.0),
    ) -> RGBDCamera:
        """Return a camera at ``eye`` looking at ``target``, ``up`` pointing up in the image.

        Defaults: :class:`CameraIntrinsics` and :class:`DepthNoise` defaults.
        """
        return cls(
            client_id,
            look_at(eye, target, up),
            intrinsics or CameraIntrinsics(),
            noise or DepthNoise(),
            seed,
        )

    def render(self) -> tuple[NDArray[np.uint8], NDArray[np.float64]]:
        """Render the scene without noise.

        Returns:
            (H, W, 3) uint8 colour image and (H, W) float64 axial depth in m (0 for no return).
        """
        k = self.intrinsics
        view = _GL_FROM_CV @ np.linalg.inv(self.T_world_camera)
        _, _, rgba, buffer, _ = p.getCameraImage(
            k.width,
            k.height,
            viewMatrix=view.T.ravel().tolist(),
            projectionMatrix=k.gl_projection().T.ravel().tolist(),
            renderer=p.ER_TINY_RENDERER,
            flags=p.ER_NO_SEGMENTATION_MASK,
            physicsClientId=self.client_id,
        )
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(k.height, k.width, 4)[..., :3].copy()
        d = np.asarray(buffer, dtype=np.float64).reshape(k.height, k.width)
        depth = k.far_m * k.near_m / (k.far_m - (k.far_m - k.near_m) * d)
        # The background is at the far plane; keep a margin for float32 depth-buffer rounding.
        depth[depth >= k.far_m * (1 - 1e-4)] = 0.0
        return rgb, depth

    def capture(self) -> CameraFrame:
        """Render the scene and corrupt the depth with the noise model.

        Returns:
            The frame: colour, noisy depth in m, K and the camera pose.
        """
        rgb, depth = self.render()
        noisy = self.noise.apply(depth, self.intrinsics.K, self._rng)
        return CameraFrame(rgb, noisy, self.intrinsics.K, self.T_world_camera.copy())


def depth_to_points(frame: CameraFrame, stride: int = 1) -> NDArray[np.float64]:
    """Back-project the pixels with depth to world points.

    Args:
        frame: The capture.
        stride: Use every ``stride``-th row and column (1 uses every pixel).

    Returns:
        (N, 3) float64 points in the world frame, m, in row-major pixel order.
    """
    if stride < 1:
        raise ValueError(f"depth_to_points: stride: expected >= 1, got {stride}")
    depth = frame.depth[::stride, ::stride]
    rows, cols = np.nonzero(np.isfinite(depth) & (depth > 0))
    z = depth[rows, cols]
    u, v = cols * stride, rows * stride
    K = frame.intrinsics
    camera = np.column_stack([(u - K[0, 2]) / K[0, 0] * z, (v - K[1, 2]) / K[1, 1] * z, z])
    rotation, translation = frame.T_world_camera[:3, :3], frame.T_world_camera[:3, 3]
    return np.asarray(camera @ rotation.T + translation, dtype=np.float64)
