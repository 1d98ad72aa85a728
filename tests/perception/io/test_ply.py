from __future__ import annotations

import logging
import struct
from pathlib import Path

import numpy as np
import pytest

from toolsmith.perception.errors import PerceptionError, PlyFormatError, PointCloudError
from toolsmith.perception.io.ply import PointCloud, read_ply, write_ply
from toolsmith.perception.io.ply_header import parse_ply_header

POINTS = np.array([[0.1, -0.2, 1.25], [0.0, 0.0, 0.0], [-3.5, 2.25, 1e-3], [7.0, 8.0, -9.5]])
COLOURS = np.array([[255, 0, 10], [1, 2, 3], [0, 0, 0], [128, 64, 32]], dtype=np.uint8)


def _write_text(tmp_path: Path, text: str, name: str = "cloud.ply") -> Path:
    path = tmp_path / name
    path.write_bytes(text.encode("ascii"))
    return path


ASCII_HEADER = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"


# Round trips through write_ply.


@pytest.mark.parametrize(
    ("binary", "big_endian"), [(False, False), (True, False), (True, True)], ids=str
)
def test_round_trip_keeps_points_and_colours(
    tmp_path: Path, binary: bool, big_endian: bool
) -> None:
    path = tmp_path / "round.ply"
    write_ply(path, POINTS, binary=binary, colours=COLOURS, big_endian=big_endian)
    cloud = read_ply(path)
    assert cloud.name == "round.ply"
    np.testing.assert_array_equal(cloud.points, POINTS.astype(np.float32).astype(np.float64))
    assert cloud.colours is not None
    np.testing.assert_array_equal(cloud.colours, COLOURS)
    fmt = parse_ply_header(path.read_bytes(), path.name).format
    expected = (
        "ascii" if not binary else ("binary_big_endian" if big_endian else "binary_little_endian")
    )
    assert fmt == expected


def test_round_trip_without_colours(tmp_path: Path) -> None:
    path = tmp_path / "plain.ply"
    write_ply(path, POINTS, binary=True)
    cloud = read_ply(path)
    assert cloud.colours is None
    assert len(cloud) == 4
    np.testing.assert_allclose(cloud.points, POINTS, rtol=1e-7, atol=1e-9)


def test_write_rejects_bad_points(tmp_path: Path) -> None:
    with pytest.raises(PointCloudError, match=r"shape \(N, 3\), got \(3, 2\)"):
        write_ply(tmp_path / "bad.ply", np.zeros((3, 2)))
    with pytest.raises(PointCloudError, match="finite"):
        write_ply(tmp_path / "bad.ply", np.array([[0.0, np.nan, 1.0]]))


# Element handling: other elements before and after the vertices, list properties.


def test_ascii_skips_list_element_before_and_camera_after(tmp_path: Path) -> None:
    text = (
        "ply\nformat ascii 1.0\ncomment made by hand\nobj_info test\n"
        "element face 2\nproperty list uchar int vertex_indices\nproperty uchar flag\n"
        "element vertex 3\nproperty double x\nproperty double y\nproperty double z\n"
        "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n"
        "element camera 1\nproperty float view_px\nproperty int viewportx\n"
        "end_header\n"
        "3 0 1 2 7\n0 1\n"
        "1 2 3 10 20 30 255\n4 5 6 40 50 60 255\n\n7 8 9 70 80 90 255\n"
        "0.5 640\n"
    )
    cloud = read_ply(_write_text(tmp_path, text))
    np.testing.assert_array_equal(cloud.points, [[1, 2, 3], [4, 5, 6], [7, 8, 9]])
    assert cloud.colours is not None
    assert cloud.colours.tolist() == [[10, 20, 30], [40, 50, 60], [70, 80, 90]]


def test_binary_big_endian_with_lists_and_trailing_element(tmp_path: Path) -> None:
    header = (
        "ply\nformat binary_big_endian 1.0\n"
        "element face 2\nproperty list uchar int vertex_indices\n"
        "element vertex 2\nproperty float x\nproperty short quality\nproperty float y\n"
        "property float z\n"
        "element camera 1\nproperty double focal\nend_header\n"
    )
    body = struct.pack(">B3i", 3, 0, 1, 2) + struct.pack(">B", 0)
    body += struct.pack(">fhff", 1.5, -7, 2.5, 3.5) + struct.pack(">fhff", -1.0, 9, 0.25, 8.0)
    body += struct.pack(">d", 525.0)
    path = tmp_path / "be.ply"
    path.write_bytes(header.encode("ascii") + body)
    cloud = read_ply(path)
    np.testing.assert_array_equal(cloud.points, [[1.5, 2.5, 3.5], [-1.0, 0.25, 8.0]])
    assert cloud.colours is None


def test_binary_little_endian_float_colours_scaled(tmp_path: Path) -> None:
    header = (
        "ply\r\nformat binary_little_endian 1.0\r\nelement vertex 1\r\nproperty float x\r\n"
        "property float y\r\nproperty float z\r\nproperty float red\r\nproperty float green\r\n"
        "property float blue\r\nend_header\r\n"
    )
    path = tmp_path / "le.ply"
    path.write_bytes(header.encode("ascii") + struct.pack("<6f", 1, 2, 3, 1.0, 0.5, 0.0))
    cloud = read_ply(path)
    np.testing.assert_array_equal(cloud.points, [[1, 2, 3]])
    assert cloud.colours is not None
    assert cloud.colours.tolist() == [[255, 128, 0]]


def test_non_finite_vertices_are_dropped_with_a_warning(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    text = ASCII_HEADER.replace("vertex 2", "vertex 3") + "property float z\nend_header\n"
    text += "1 2 3\nnan nan nan\n4 5 6\n"
    with caplog.at_level(logging.WARNING, logger="toolsmith.perception.io.ply"):
        cloud = read_ply(_write_text(tmp_path, text))
    np.testing.assert_array_equal(cloud.points, [[1, 2, 3], [4, 5, 6]])
    assert "dropped 1 non-finite" in caplog.text


def test_point_cloud_is_validated_and_read_only() -> None:
    cloud = PointCloud("mem", POINTS, COLOURS)
    with pytest.raises(ValueError, match="read-only"):
        cloud.points[0, 0] = 5.0
    with pytest.raises(PointCloudError, match=r"mem: colours must be uint8 of shape \(4, 3\)"):
        PointCloud("mem", POINTS, COLOURS[:2])
    with pytest.raises(PointCloudError, match=r"mem: points must have shape"):
        PointCloud("mem", np.zeros(3))


# Malformed files: each message names the file and where.


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("plx\nformat ascii 1.0\nend_header\n", r"cloud\.ply:1: not a PLY file: no 'ply'"),
        ("ply\nformat ascii 1.0\nelement vertex 0\n", r"cloud\.ply:1: .*no 'end_header' line"),
        ("plyfoo\nformat ascii 1.0\nend_header\n", r"cloud\.ply:1: expected 'ply', got 'plyfoo'"),
        ("ply\nformat text 1.0\nend_header\n", r"cloud\.ply:2: expected 'format <ascii\|"),
        ("ply\nformat ascii 2.0\nend_header\n", r"cloud\.ply:2: unsupported PLY version '2\.0'"),
        ("ply\nelement vertex 1\nproperty float x\nend_header\n", r"cloud\.ply: no 'format' line"),
        (
            "ply\nformat ascii 1.0\nproperty float x\nend_header\n",
            r"cloud\.ply:3: 'property' before any 'element'",
        ),
        (
            "ply\nformat ascii 1.0\nelement vertex -4\nend_header\n",
            r"cloud\.ply:3: element 'vertex': expected a row count >= 0, got '-4'",
        ),
        (
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty real x\nend_header\n",
            r"cloud\.ply:4: unknown property type 'real'",
        ),
        (
            "ply\nformat ascii 1.0\nelement face 1\nproperty list float int idx\nend_header\n",
            r"cloud\.ply:4: a list length type must be an integer, got float",
        ),
        (
            ASCII_HEADER + "property float x\nend_header\n",
            r"cloud\.ply:6: property 'x' declared twice",
        ),
        (
            "ply\nformat ascii 1.0\nvertices 3\nend_header\n",
            r"cloud\.ply:3: unknown header keyword",
        ),
        (
            "ply\nformat ascii 1.0\nelement face 0\nend_header\n",
            r"cloud\.ply: no 'element vertex' in the header \(elements: face\)",
        ),
        (
            ASCII_HEADER + "end_header\n1 2\n3 4\n",
            r"cloud\.ply:3: element vertex has no property 'z' \(properties: x, y\)",
        ),
    ],
    ids=lambda v: v[:30] if isinstance(v, str) else v,
)
def test_malformed_header(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(PlyFormatError, match=message):
        read_ply(_write_text(tmp_path, text))


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("1 2 3\n4 5\n", r"cloud\.ply:9: element 'vertex' row has 2 values, expected 3 \(x y z\)"),
        (
            "1 2 3\n4 five 6\n",
            r"cloud\.ply:9: element 'vertex' property 'y': expected a number, got 'five'",
        ),
        ("1 2 3\n", r"cloud\.ply:\d+: file ends after 1 of 2 rows of element 'vertex'"),
    ],
)
def test_malformed_ascii_body(tmp_path: Path, body: str, message: str) -> None:
    text = ASCII_HEADER + "property float z\nend_header\n" + body
    with pytest.raises(PlyFormatError, match=message):
        read_ply(_write_text(tmp_path, text))


def test_malformed_ascii_list_row(tmp_path: Path) -> None:
    header = (
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
        "property float z\nelement face 2\nproperty list uchar int idx\nend_header\n"
    )
    with pytest.raises(
        PlyFormatError,
        match=r"cloud\.ply:12: element 'face' row has 3 values, its properties take 4",
    ):
        read_ply(_write_text(tmp_path, header + "0 0 0\n3 0 1 2\n3 0 1\n"))
    with pytest.raises(
        PlyFormatError, match=r"cloud\.ply:11: list 'idx': expected a length >= 0, got '-1'"
    ):
        read_ply(_write_text(tmp_path, header + "0 0 0\n-1\n0\n"))


def test_truncated_binary_body(tmp_path: Path) -> None:
    path = tmp_path / "short.ply"
    write_ply(path, POINTS, binary=True)
    path.write_bytes(path.read_bytes()[:-5])
    with pytest.raises(
        PlyFormatError, match=r"short\.ply: byte \d+: file ends in row 3 of 4 of element 'vertex'"
    ):
        read_ply(path)


def test_binary_list_with_negative_length(tmp_path: Path) -> None:
    header = (
        "ply\nformat binary_little_endian 1.0\nelement face 1\nproperty list char int idx\n"
        "element vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
    )
    path = tmp_path / "neg.ply"
    path.write_bytes(header.encode("ascii") + struct.pack("<b", -2))
    with pytest.raises(
        PlyFormatError,
        match=r"neg\.ply: byte \d+: row 0 of element 'face': list 'idx' has negative length -2",
    ):
        read_ply(path)


def test_missing_file_is_a_perception_error(tmp_path: Path) -> None:
    with pytest.raises(PerceptionError, match=r"absent\.ply: cannot read"):
        read_ply(tmp_path / "absent.ply")


# The recorded real scans.


def test_real_scans_load(shared_data: Path) -> None:
    scans = shared_data / "real_scans"
    beans = read_ply(scans / "beans_tin.ply")
    assert beans.points.shape == (1271, 3)
    assert beans.colours is not None
    assert beans.colours[0].tolist() == [166, 86, 40]
    assert 1.1 < beans.points[:, 2].min() < beans.points[:, 2].max() < 1.3
    gelatin = read_ply(scans / "gelatin_box.ply")
    assert parse_ply_header((scans / "gelatin_box.ply").read_bytes(), "g").format == (
        "binary_little_endian"
    )
    assert gelatin.points.shape == (5153, 3)
    assert gelatin.colours is None
    purple = read_ply(scans / "purple_block.ply")
    np.testing.assert_allclose(purple.points[0], [0.059597149, -0.057260003, 1.2270001], rtol=1e-7)


def test_a_bad_byte_in_the_header_names_the_line_and_byte_offset(tmp_path: Path) -> None:
    data = (
        b"ply\nformat ascii 1.0\ncomment caf\xe9\nelement vertex 0\nproperty float x\nend_header\n"
    )
    path = tmp_path / "scan.ply"
    path.write_bytes(data)
    at = data.index(b"\xe9")
    expected = rf"^scan\.ply:3: header is not ASCII text: byte 0xe9 at byte offset {at}$"
    with pytest.raises(PlyFormatError, match=expected):
        read_ply(path)


def test_a_bad_byte_in_an_ascii_body_names_the_line_and_byte_offset(tmp_path: Path) -> None:
    head = (ASCII_HEADER + "property float z\nend_header\n").encode("ascii")
    path = tmp_path / "scan.ply"
    path.write_bytes(head + b"1 2 3\n4 \xff 6\n")
    at = len(head) + 8
    expected = rf"^scan\.ply:9: body is not ASCII text: byte 0xff at byte offset {at}$"
    with pytest.raises(PlyFormatError, match=expected):
        read_ply(path)


def test_a_byte_order_mark_before_the_magic_line_is_skipped(tmp_path: Path) -> None:
    path = tmp_path / "bom.ply"
    rows = "\n".join(f"{i} {i * 2} {i * 3}" for i in range(3))
    header = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
    path.write_bytes(b"\xef\xbb\xbf" + f"{header}property float z\nend_header\n{rows}\n".encode())
    cloud = read_ply(path)
    assert cloud.points.shape == (3, 3)
    assert cloud.points[2].tolist() == [2.0, 4.0, 6.0]


def test_a_bad_header_byte_after_a_mark_is_named_at_its_file_offset(tmp_path: Path) -> None:
    path = tmp_path / "bom.ply"
    header = b"ply\nformat ascii 1.0\ncomment \xff\nelement vertex 0\nproperty float x\n"
    path.write_bytes(b"\xef\xbb\xbf" + header + b"end_header\n")
    at = 3 + header.index(b"\xff")
    with pytest.raises(PlyFormatError, match=f"bom.ply:3: .*byte 0xff at byte offset {at}$"):
        read_ply(path)
