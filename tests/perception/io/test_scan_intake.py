"""Tests of perception.io.scan: real object scans pass; implausible clouds are refused by file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from toolsmith.perception.errors import PlyFormatError, PointCloudError
from toolsmith.perception.io.ply import read_ply, write_ply
from toolsmith.perception.io.scan import MAX_EXTENT_M, check_scan, read_scan


def _box(count: int = 200, size_m: float = 0.1, at: float = 1.2) -> np.ndarray:
    """A box-shaped cloud ``size_m`` across, ``at`` metres in front of the camera."""
    rng = np.random.default_rng(3)
    points = rng.uniform(0.0, size_m, (count, 3))
    points[:, 2] += at
    return points


def test_the_real_scans_pass(shared_data: Path) -> None:
    files = sorted((shared_data / "real_scans").glob("*.ply"))
    assert len(files) == 6
    for path in files:
        assert len(read_scan(path)) == len(read_ply(path))


@pytest.mark.parametrize(("scale", "unit"), [(1000.0, "millimetres"), (100.0, "centimetres")])
def test_a_real_scan_in_another_unit_names_the_file_and_the_extent(
    shared_data: Path, tmp_path: Path, scale: float, unit: str
) -> None:
    points = read_ply(shared_data / "real_scans" / "beans_tin.ply").points * scale
    path = tmp_path / "beans_tin.ply"
    write_ply(path, points)
    with pytest.raises(PointCloudError) as caught:
        read_scan(path)
    message = str(caught.value)
    assert message.startswith("beans_tin.ply: a coordinate of "), unit
    assert "expected an object scan in metres" in message


def test_a_cloud_spread_over_metres_is_refused_with_its_extent(tmp_path: Path) -> None:
    path = tmp_path / "room.ply"
    write_ply(path, _box(size_m=3.5, at=0.5))
    expected = r"^room\.ply: the points span 3\.\d+ m; expected one object scanned in metres, "
    with pytest.raises(PointCloudError, match=expected) as caught:
        read_scan(path)
    assert f"under {MAX_EXTENT_M:g} m across" in str(caught.value)


def test_huge_coordinates_are_refused_before_any_voxel_grid(tmp_path: Path) -> None:
    path = tmp_path / "far.ply"
    write_ply(path, _box(at=3.0e7))
    with pytest.raises(PointCloudError, match=r"^far\.ply: a coordinate of 3e\+07 m; "):
        read_scan(path)


def test_too_few_distinct_points_are_counted(tmp_path: Path) -> None:
    path = tmp_path / "scan.ply"
    write_ply(path, np.repeat(_box(count=3), 20, axis=0))
    with pytest.raises(PointCloudError, match=r"^scan\.ply: 3 distinct points; need at least 10$"):
        read_scan(path)


def test_points_on_one_line_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "stick.ply"
    write_ply(path, np.outer(np.linspace(0.0, 0.1, 40), [1.0, 0.5, 0.25]) + np.array([0, 0, 1.2]))
    with pytest.raises(
        PointCloudError, match=r"^stick\.ply: all 40 distinct points lie on one line"
    ):
        read_scan(path)


def test_an_infinite_coordinate_names_the_file_and_vertex(tmp_path: Path) -> None:
    path = tmp_path / "scan.ply"
    path.write_bytes(
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        b"property float z\nend_header\n0 0 1\n0 inf 1\nnan nan nan\n"
    )
    with pytest.raises(
        PlyFormatError, match=r"^scan\.ply: vertex 1 of 3: coordinates \[0\.0, inf, 1\.0\]"
    ):
        read_ply(path)


def test_check_scan_names_the_cloud_as_asked() -> None:
    from toolsmith.perception.io.ply import PointCloud

    cloud = PointCloud("inline", np.zeros((12, 3)))
    with pytest.raises(PointCloudError, match=r"^shown\.ply: 1 distinct points"):
        check_scan(cloud, "shown.ply")
