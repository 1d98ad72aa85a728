"""Snapshots: the PNG writer, the depth colour map and the saved picture of a world."""

from __future__ import annotations

import errno
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest

from toolsmith.worlds import files as files_module
from toolsmith.worlds.camera import CameraIntrinsics
from toolsmith.worlds.errors import FileAccessError
from toolsmith.worlds.scenario import DEFAULT_SCENARIO
from toolsmith.worlds.snapshot import colorize_depth, save_snapshot, write_png
from toolsmith.worlds.world import World, WorldConfig


def read_png(path: Path) -> np.ndarray:
    """Decode an 8-bit RGB PNG written without filters (what write_png writes)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    offset, chunks = 8, {}
    while offset < len(data):
        (length,) = struct.unpack(">I", data[offset : offset + 4])
        tag = data[offset + 4 : offset + 8]
        payload = data[offset + 8 : offset + 8 + length]
        (crc,) = struct.unpack(">I", data[offset + 8 + length : offset + 12 + length])
        assert crc == zlib.crc32(tag + payload) & 0xFFFFFFFF
        chunks[tag] = payload
        offset += 12 + length
    width, height, depth, colour, *_ = struct.unpack(">IIBBBBB", chunks[b"IHDR"])
    assert (depth, colour) == (8, 2) and b"IEND" in chunks
    rows = np.frombuffer(zlib.decompress(chunks[b"IDAT"]), dtype=np.uint8).reshape(height, -1)
    assert not rows[:, 0].any()
    return rows[:, 1:].reshape(height, width, 3)


def test_png_round_trip(tmp_path: Path) -> None:
    image = np.random.default_rng(0).integers(0, 256, size=(7, 5, 3), dtype=np.uint8)
    write_png(tmp_path / "x.png", image)
    np.testing.assert_array_equal(read_png(tmp_path / "x.png"), image)
    with pytest.raises(ValueError, match=r"expected an \(H, W, 3\) uint8 image"):
        write_png(tmp_path / "y.png", image.astype(np.float64))


def test_a_png_on_a_full_disk_keeps_the_previous_picture_and_no_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "x.png"
    write_png(path, np.zeros((2, 2, 3), dtype=np.uint8))
    before = path.read_bytes()

    def full_disk(*args: object) -> int:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(files_module.os, "write", full_disk)
    with pytest.raises(FileAccessError, match=r"x\.png: the disk is full.*previous file is kept"):
        write_png(path, np.full((3, 3, 3), 255, dtype=np.uint8))
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["x.png"]


def test_depth_colours_near_yellow_far_purple_missing_black() -> None:
    depth = np.array([[0.0, 1.0, 2.0, np.nan]])
    image = colorize_depth(depth, near_m=1.0, far_m=2.0)
    assert image[0, 0].tolist() == [0, 0, 0] and image[0, 3].tolist() == [0, 0, 0]
    assert image[0, 1].tolist() == [253, 231, 37] and image[0, 2].tolist() == [68, 1, 84]


def test_snapshot_shows_rgb_depth_and_overview(tmp_path: Path) -> None:
    intrinsics = CameraIntrinsics.from_vertical_fov(width=160, height=120)
    config = WorldConfig(settle_s=0.0, intrinsics=intrinsics)
    with World.create(DEFAULT_SCENARIO, config=config) as world:
        out = save_snapshot(world, tmp_path / "two.png")
        assert read_png(out).shape == (120, 160 + 4 + 160, 3)
        wide = read_png(save_snapshot(world, tmp_path / "three.png", overview=True))
        assert wide.shape == (120, 2 * 164 + 120 * 16 // 9, 3)
        assert wide[:, 328:].std() > 10  # the overview is a picture, not a blank
        after_snapshots = world.camera.capture()
    with World.create(DEFAULT_SCENARIO, config=config) as fresh:
        first_capture = fresh.camera.capture()
    # The snapshots used their own camera, so the world camera's noise sequence is unchanged.
    np.testing.assert_array_equal(after_snapshots.depth, first_capture.depth)
