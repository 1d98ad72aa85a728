"""Pictures of a world for people: the camera's RGB and depth side by side, optionally an overview.

The PNG writer is a few lines of ``zlib`` and ``struct`` (8-bit RGB, no interlacing), so no
imaging library is needed. Depth is colour-mapped with a five-stop viridis-like ramp: near is
yellow, far is purple, no return is black.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from toolsmith.worlds import layout
from toolsmith.worlds.camera import CameraIntrinsics, RGBDCamera
from toolsmith.worlds.depth_noise import DepthNoise
from toolsmith.worlds.files import write_atomic

if TYPE_CHECKING:
    from toolsmith.worlds.world import World

_RAMP = np.array(
    [[253, 231, 37], [94, 201, 98], [33, 145, 140], [59, 82, 139], [68, 1, 84]], dtype=np.float64
)
"""Colour stops from near to far (viridis, reversed)."""

_GAP_PX = 4
"""Width of the white strip between panels."""


def colorize_depth(
    depth_m: NDArray[np.float64], near_m: float | None = None, far_m: float | None = None
) -> NDArray[np.uint8]:
    """Return an (H, W, 3) uint8 picture of an (H, W) depth image in m (0 or NaN: no return).

    Args:
        depth_m: The depth image.
        near_m: Depth drawn yellow; default the 1st percentile of the valid depths.
        far_m: Depth drawn purple; default the 99th percentile.
    """
    valid = np.isfinite(depth_m) & (depth_m > 0)
    image = np.zeros((*depth_m.shape, 3), dtype=np.uint8)
    if not valid.any():
        return image
    values = depth_m[valid]
    low = float(np.percentile(values, 1)) if near_m is None else near_m
    high = float(np.percentile(values, 99)) if far_m is None else far_m
    t = np.clip((values - low) / max(high - low, 1e-9), 0.0, 1.0) * (len(_RAMP) - 1)
    index = np.minimum(t.astype(int), len(_RAMP) - 2)
    frac = (t - index)[:, None]
    colours = _RAMP[index] * (1 - frac) + _RAMP[index + 1] * frac
    image[valid] = np.round(colours).astype(np.uint8)
    return image


def write_png(path: Path, rgb: NDArray[np.uint8]) -> None:
    """Write an (H, W, 3) uint8 image as an 8-bit RGB PNG file, atomically.

    Raises:
        ValueError: The image is not (H, W, 3) uint8.
        FileAccessError: The file cannot be written (a full disk keeps the previous one).
    """
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(
            f"write_png: expected an (H, W, 3) uint8 image, got {rgb.dtype} {rgb.shape}"
        )
    height, width, _ = rgb.shape
    rows = np.hstack([np.zeros((height, 1), dtype=np.uint8), rgb.reshape(height, width * 3)])
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    data = b"\x89PNG\r\n\x1a\n"
    data += _chunk(b"IHDR", header) + _chunk(b"IDAT", zlib.compress(rows.tobytes(), 6))
    data += _chunk(b"IEND", b"")
    write_atomic(path, data)


def _chunk(tag: bytes, payload: bytes) -> bytes:
    """Return one PNG chunk: length, tag, payload and CRC."""
    crc = zlib.crc32(tag + payload) & 0xFFFFFFFF
    return struct.pack(">I", len(payload)) + tag + payload + struct.pack(">I", crc)


def overview_camera(world: World, height: int) -> RGBDCamera:
    """Return the wide virtual camera that sees the whole scene, ``height`` pixels tall (16:9)."""
    intrinsics = CameraIntrinsics.from_vertical_fov(50.0, width=height * 16 // 9, height=height)
    return RGBDCamera.looking_at(
        world.client_id,
        layout.OVERVIEW_EYE_M,
        layout.OVERVIEW_TARGET_M,
        intrinsics,
        DepthNoise.none(),
        world.seed,
    )


def save_snapshot(world: World, out_png: Path, overview: bool = False) -> Path:
    """Save the fixed camera's RGB and depth side by side (and an overview) as a PNG.

    The capture uses a copy of the world's camera with the world's seed, so taking a snapshot
    leaves the camera's own noise sequence untouched.

    Args:
        world: The world to picture.
        out_png: The file to write; its folder must exist.
        overview: Add a third, wide view of the whole scene from a second virtual camera.

    Returns:
        ``out_png``.
    """
    camera = world.camera
    copy = RGBDCamera(
        world.client_id, camera.T_world_camera, camera.intrinsics, camera.noise, world.seed
    )
    frame = copy.capture()
    panels = [frame.rgb, colorize_depth(frame.depth)]
    if overview:
        panels.append(overview_camera(world, frame.rgb.shape[0]).render()[0])
    gap = np.full((frame.rgb.shape[0], _GAP_PX, 3), 255, dtype=np.uint8)
    joined = [panels[0]]
    for panel in panels[1:]:
        joined += [gap, panel]
    write_png(Path(out_png), np.hstack(joined))
    return Path(out_png)
