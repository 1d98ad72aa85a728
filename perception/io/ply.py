"""Point clouds from ``.ply`` files: ASCII and binary (either byte order), and a writer.

The header is parsed by :mod:`perception.io.ply_header`; the bodies of its elements follow in header
order. Every element is read in that order with its own property types, so a ``face`` list before
the vertices or PCL's ``element camera 1`` after them is stepped over and its layout checked, but
only the ``vertex`` element's ``x, y, z`` (and ``red, green, blue`` where present) are kept.
Errors name the file and the header line, the body line (ASCII) or the byte offset and row
(binary).
"""

from __future__ import annotations

import logging
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from toolsmith.perception.errors import PlyFormatError, PointCloudError
from toolsmith.perception.io.ply_header import (
    STRUCT_CODES,
    PlyElement,
    PlyHeader,
    PlyProperty,
    parse_ply_header,
)
from toolsmith.worlds.files import write_atomic

logger = logging.getLogger(__name__)


AXES: tuple[str, str, str] = ("x", "y", "z")
"""Vertex properties read as the position, in this order."""

COLOUR_NAMES: tuple[str, str, str] = ("red", "green", "blue")
"""Vertex properties read as the colour, in this order."""


@dataclass(frozen=True)
class PointCloud:
    """A point cloud read from a file or built in memory.

    Attributes:
        name: Where the cloud came from (the file name for a read cloud).
        points: (N, 3) float64 positions in metres, in the frame of the source (the camera
            frame for the real scans); finite; read-only.
        colours: (N, 3) uint8 RGB per point, or None when the source has no colour; read-only.
    """

    name: str
    points: NDArray[np.float64]
    colours: NDArray[np.uint8] | None = None

    def __post_init__(self) -> None:
        points = np.array(self.points, dtype=np.float64, copy=True)
        if points.ndim != 2 or points.shape[1] != 3:
            raise PointCloudError(f"{self.name}: points must have shape (N, 3), got {points.shape}")
        if not np.isfinite(points).all():
            raise PointCloudError(f"{self.name}: points must be finite")
        points.setflags(write=False)
        object.__setattr__(self, "points", points)
        if self.colours is None:
            return
        colours = np.asarray(self.colours)
        if colours.shape != points.shape or colours.dtype != np.uint8:
            raise PointCloudError(
                f"{self.name}: colours must be uint8 of shape {points.shape}, "
                f"got {colours.dtype} of shape {colours.shape}"
            )
        colours = colours.copy()
        colours.setflags(write=False)
        object.__setattr__(self, "colours", colours)

    def __len__(self) -> int:
        return int(self.points.shape[0])


def read_ply(path: Path | str) -> PointCloud:
    """Read the vertices (and colours, where present) of a ``.ply`` file.

    Vertices with a ``nan`` coordinate (PCL writes ``nan`` for invalid depth pixels) are
    dropped, with a warning logged; an infinite coordinate is refused.

    Args:
        path: The ``.ply`` file.

    Returns:
        The cloud, named after the file, with positions as float64 metres.

    Raises:
        PlyFormatError: The file cannot be read, or is not a well-formed PLY file with a
            ``vertex`` element holding scalar ``x, y, z`` properties of finite or ``nan`` values.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as error:
        raise PlyFormatError(f"{path}: cannot read: {error.strerror or error}") from error
    header = parse_ply_header(data, path.name)
    vertex = _vertex_element(header, path.name)
    if header.format == "ascii":
        columns = _read_ascii_body(data, header, path.name)
    else:
        columns = _read_binary_body(data, header, path.name)
    return _cloud_from_columns(columns[vertex.name], vertex, path.name)


def _vertex_element(header: PlyHeader, name: str) -> PlyElement:
    """The ``vertex`` element, checked to hold scalar x, y and z."""
    vertex = next((e for e in header.elements if e.name == "vertex"), None)
    if vertex is None:
        found = ", ".join(e.name for e in header.elements) or "none"
        raise PlyFormatError(f"{name}: no 'element vertex' in the header (elements: {found})")
    for axis in AXES:
        prop = vertex.find(axis)
        if prop is None:
            listed = ", ".join(p.name for p in vertex.properties) or "none"
            raise PlyFormatError(
                f"{name}:{vertex.line}: element vertex has no property {axis!r} "
                f"(properties: {listed})"
            )
        if prop.is_list:
            raise PlyFormatError(f"{name}:{prop.line}: vertex property {axis!r} is a list")
    return vertex


Columns = dict[str, NDArray[np.float64]]
"""Scalar property name -> (count,) values of one element."""


def _read_ascii_body(data: bytes, header: PlyHeader, name: str) -> dict[str, Columns]:
    """Every element's scalar columns from an ASCII body (one row a line; blank lines skipped)."""
    try:
        text = data[header.body_offset :].decode("ascii")
    except UnicodeDecodeError as error:
        at = header.body_offset + error.start
        line = header.body_line + data[header.body_offset : at].count(b"\n")
        raise PlyFormatError(
            f"{name}:{line}: body is not ASCII text: byte 0x{data[at : at + 1].hex()} at byte "
            f"offset {at}"
        ) from None
    rows = [(n, s.split()) for n, s in enumerate(text.split("\n"), header.body_line) if s.strip()]
    result: dict[str, Columns] = {}
    start = 0
    for element in header.elements:
        chunk = rows[start : start + element.count]
        if len(chunk) < element.count:
            raise PlyFormatError(
                f"{name}:{header.body_line + text.count(chr(10))}: file ends after "
                f"{len(chunk)} of {element.count} rows of element {element.name!r}"
            )
        if element.has_lists:
            result[element.name] = _ascii_list_rows(chunk, element, name)
        else:
            result[element.name] = _ascii_scalar_rows(chunk, element, name)
        start += element.count
    if start < len(rows):
        extra = len(rows) - start
        logger.warning(
            "%s:%d: %d lines after the last element ignored", name, rows[start][0], extra
        )
    return result


def _ascii_scalar_rows(
    chunk: list[tuple[int, list[str]]], element: PlyElement, name: str
) -> Columns:
    """Columns of an element with only scalar properties: every row has one token each."""
    width = len(element.properties)
    for line, tokens in chunk:
        if len(tokens) != width:
            raise PlyFormatError(
                f"{name}:{line}: element {element.name!r} row has {len(tokens)} values, "
                f"expected {width} ({' '.join(p.name for p in element.properties)})"
            )
    try:
        table = np.array([tokens for _, tokens in chunk], dtype=np.float64).reshape(-1, width)
    except ValueError:
        table = np.array(
            [
                [
                    _ascii_number(t, p, element, name, line)
                    for p, t in zip(element.properties, tokens, strict=True)
                ]
                for line, tokens in chunk
            ],
            dtype=np.float64,
        ).reshape(-1, width)
    return {p.name: _as_declared(table[:, i], p) for i, p in enumerate(element.properties)}


def _ascii_list_rows(chunk: list[tuple[int, list[str]]], element: PlyElement, name: str) -> Columns:
    """Scalar columns of an element with list properties, read token by token."""
    values: dict[str, list[float]] = {p.name: [] for p in element.properties if not p.is_list}
    for line, tokens in chunk:
        at = 0
        for prop in element.properties:
            if at >= len(tokens):
                raise PlyFormatError(
                    f"{name}:{line}: element {element.name!r} row ends before property "
                    f"{prop.name!r}"
                )
            number = _ascii_number(tokens[at], prop, element, name, line)
            if not prop.is_list:
                values[prop.name].append(number)
                at += 1
                continue
            if number < 0 or number != int(number):
                raise PlyFormatError(
                    f"{name}:{line}: list {prop.name!r}: expected a length >= 0, got {tokens[at]!r}"
                )
            at += 1 + int(number)
        if at != len(tokens):
            raise PlyFormatError(
                f"{name}:{line}: element {element.name!r} row has {len(tokens)} values, "
                f"its properties take {at}"
            )
    return {
        p.name: _as_declared(np.asarray(values[p.name], dtype=np.float64), p)
        for p in element.properties
        if not p.is_list
    }


def _as_declared(column: NDArray[np.float64], prop: PlyProperty) -> NDArray[np.float64]:
    """ASCII values rounded to a declared ``float`` (float32) type, as a binary body stores them."""
    if prop.type_code == "f4":
        return column.astype(np.float32).astype(np.float64)
    return column


def _ascii_number(
    token: str, prop: PlyProperty, element: PlyElement, name: str, line: int
) -> float:
    """One ASCII value as a float, or an error naming the line and property."""
    try:
        return float(token)
    except ValueError:
        raise PlyFormatError(
            f"{name}:{line}: element {element.name!r} property {prop.name!r}: "
            f"expected a number, got {token!r}"
        ) from None


def _read_binary_body(data: bytes, header: PlyHeader, name: str) -> dict[str, Columns]:
    """Every element's scalar columns from a binary body in the header's byte order."""
    order = "<" if header.format == "binary_little_endian" else ">"
    result: dict[str, Columns] = {}
    offset = header.body_offset
    for element in header.elements:
        if element.has_lists:
            result[element.name], offset = _binary_list_rows(data, offset, element, order, name)
            continue
        dtype = np.dtype([(p.name, order + p.type_code) for p in element.properties])
        size = dtype.itemsize * element.count
        if offset + size > len(data):
            row = (len(data) - offset) // max(dtype.itemsize, 1)
            raise PlyFormatError(
                f"{name}: byte {len(data)}: file ends in row {row} of {element.count} of element "
                f"{element.name!r} ({dtype.itemsize} bytes a row from byte {offset})"
            )
        table = np.frombuffer(data, dtype=dtype, count=element.count, offset=offset)
        result[element.name] = {
            p.name: table[p.name].astype(np.float64) for p in element.properties
        }
        offset += size
    if offset < len(data):
        logger.warning("%s: %d bytes after the last element ignored", name, len(data) - offset)
    return result


def _binary_list_rows(
    data: bytes, offset: int, element: PlyElement, order: str, name: str
) -> tuple[Columns, int]:
    """Scalar columns of a binary element with list properties, and the offset after it."""
    values: dict[str, list[float]] = {p.name: [] for p in element.properties if not p.is_list}
    for row in range(element.count):
        for prop in element.properties:
            code = prop.count_code if prop.count_code is not None else prop.type_code
            width = np.dtype(code).itemsize
            if offset + width > len(data):
                raise PlyFormatError(
                    f"{name}: byte {offset}: file ends in row {row} of element "
                    f"{element.name!r} at property {prop.name!r}"
                )
            (value,) = struct.unpack_from(order + STRUCT_CODES[code], data, offset)
            offset += width
            if not prop.is_list:
                values[prop.name].append(float(value))
                continue
            if value < 0:
                raise PlyFormatError(
                    f"{name}: byte {offset - width}: row {row} of element {element.name!r}: "
                    f"list {prop.name!r} has negative length {value}"
                )
            offset += int(value) * np.dtype(prop.type_code).itemsize
        if offset > len(data):
            raise PlyFormatError(
                f"{name}: byte {len(data)}: file ends in row {row} of element {element.name!r}"
            )
    return {key: np.asarray(column, dtype=np.float64) for key, column in values.items()}, offset


def _cloud_from_columns(columns: Columns, vertex: PlyElement, name: str) -> PointCloud:
    """Build the cloud from the vertex columns, dropping points with a ``nan`` coordinate.

    Raises:
        PlyFormatError: A vertex has an infinite coordinate (its index named).
    """
    points = np.column_stack([columns[axis] for axis in AXES]).reshape(-1, 3)
    infinite = np.flatnonzero(np.isinf(points).any(axis=1))
    if len(infinite):
        first = int(infinite[0])
        raise PlyFormatError(
            f"{name}: vertex {first} of {len(points)}: coordinates {points[first].tolist()}; "
            f"expected finite numbers ({len(infinite)} vertices have an infinite one)"
        )
    colours = None
    if all(vertex.find(c) is not None for c in COLOUR_NAMES):
        colours = _colours(np.column_stack([columns[c] for c in COLOUR_NAMES]), vertex)
    finite = np.isfinite(points).all(axis=1)
    if not finite.all():
        logger.warning("%s: dropped %d non-finite vertices", name, int((~finite).sum()))
        points = points[finite]
        colours = None if colours is None else colours[finite]
    return PointCloud(name=name, points=points, colours=colours)


def _colours(values: NDArray[np.float64], vertex: PlyElement) -> NDArray[np.uint8]:
    """Colour columns as uint8: integers clipped to 0-255, floats in [0, 1] scaled by 255."""
    red = vertex.find("red")
    channel = np.nan_to_num(values.reshape(-1, 3), nan=0.0)
    if red is not None and red.type_code[0] == "f" and channel.size and channel.max() <= 1.0:
        channel = np.rint(channel * 255.0)
    return np.clip(channel, 0, 255).astype(np.uint8)


def write_ply(
    path: Path | str,
    points: NDArray[np.float64],
    binary: bool = False,
    *,
    colours: NDArray[np.uint8] | None = None,
    big_endian: bool = False,
) -> None:
    """Write points (and optional colours) as a PLY ``vertex`` element of float32 x, y, z.

    Args:
        path: The file to write, atomically (a failed write keeps the previous file).
        points: (N, 3) positions in metres; stored as float32, as PCL stores them.
        binary: Write a binary body instead of ASCII.
        colours: Optional (N, 3) uint8 RGB, written as ``uchar red, green, blue``.
        big_endian: With ``binary``, write big-endian instead of little-endian.

    Raises:
        PointCloudError: ``points`` or ``colours`` have the wrong shape or dtype, or ``points``
            are non-finite.
        FileAccessError: The file cannot be written (the path and the reason named).
    """
    path = Path(path)
    cloud = PointCloud(path.name, np.asarray(points, dtype=np.float64), colours)
    order = ">" if big_endian else "<"
    fields = [(axis, order + "f4") for axis in AXES]
    if cloud.colours is not None:
        fields += [(channel, "u1") for channel in COLOUR_NAMES]
    rows = np.empty(len(cloud), dtype=np.dtype(fields))
    for i, axis in enumerate(AXES):
        rows[axis] = cloud.points[:, i]
    if cloud.colours is not None:
        for i, channel in enumerate(COLOUR_NAMES):
            rows[channel] = cloud.colours[:, i]
    fmt = f"binary_{'big' if big_endian else 'little'}_endian" if binary else "ascii"
    lines = [
        "ply",
        f"format {fmt} 1.0",
        "comment toolsmith perception.ply",
        f"element vertex {len(cloud)}",
    ]
    lines += [f"property float {axis}" for axis in AXES]
    if cloud.colours is not None:
        lines += [f"property uchar {channel}" for channel in COLOUR_NAMES]
    header = ("\n".join([*lines, "end_header"]) + "\n").encode("ascii")
    if binary:
        write_atomic(path, header + rows.tobytes())
        return
    xyz = rows[list(AXES)]
    text = [" ".join(f"{float(v):.9g}" for v in row) for row in xyz.tolist()]
    if cloud.colours is not None:
        text = [
            f"{t} {r} {g} {b}" for t, (r, g, b) in zip(text, cloud.colours.tolist(), strict=True)
        ]
    write_atomic(path, header + "".join(t + "\n" for t in text).encode("ascii"))
