"""ESF descriptor tables in the layout of the recorded ``real_scans/pcl_esf_sample.csv``.

The header is ``Name,Feature1,...,Feature640,`` and each row ``<cloud file name>,<640 values>,``;
the trailing comma (an empty last cell, as the recorded file has) is written and accepted but not
required. Errors name the file, the 1-based line and the 1-based column with its header.
"""

from __future__ import annotations

import csv
import math
import zlib
from collections.abc import Iterable
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from toolsmith.perception.errors import FeatureTableError, PointCloudError
from toolsmith.perception.esf import ESF_LENGTH, esf_descriptor
from toolsmith.perception.io.scan import read_scan
from toolsmith.worlds.errors import FileAccessError
from toolsmith.worlds.files import read_text, write_atomic

NAME_COLUMN = "Name"
"""Header of the first column, the cloud's file name."""

FEATURE_COLUMNS: tuple[str, ...] = tuple(f"Feature{i}" for i in range(1, ESF_LENGTH + 1))
"""Headers of the 640 descriptor columns."""


class FeatureRow(NamedTuple):
    """One row of a descriptor table.

    Attributes:
        name: The cloud's file name (for example ``beans_tin.ply``).
        features: (640,) float64 ESF descriptor, blocks in ``perception.esf.ESF_BLOCKS`` order.
    """

    name: str
    features: NDArray[np.float64]


def cloud_seed(seed: int, name: str) -> np.random.Generator:
    """The sampling generator of one cloud: from the table's seed and the cloud's file name.

    A cloud's row thus depends on neither the order nor the number of files in its folder.

    Args:
        seed: The table's seed, >= 0.
        name: The cloud's file name.

    Returns:
        A generator seeded by ``(seed, crc32(name))``.
    """
    return np.random.default_rng([seed, zlib.crc32(name.encode("utf-8"))])


def write_features_csv(clouds_dir: Path | str, out: Path | str, seed: int = 0) -> list[FeatureRow]:
    """Compute the ESF descriptor of every ``.ply`` file in a folder and write the table.

    Args:
        clouds_dir: Folder whose ``*.ply`` files (not those of subfolders) are read, in sorted
            file-name order.
        out: The CSV file to write (overwritten).
        seed: Seed of the triangle sampling, >= 0 (see :func:`cloud_seed`).

    Returns:
        The rows written, in file order.

    Raises:
        FeatureTableError: The folder is missing or holds no ``.ply`` file.
        PlyFormatError: A cloud file is malformed.
        PointCloudError: A cloud is not a plausible object scan in metres, or is degenerate for
            the descriptor (the file named).
    """
    folder = Path(clouds_dir)
    if not folder.is_dir():
        raise FeatureTableError(f"{folder}: not a folder")
    files = sorted(p for p in folder.glob("*.ply") if p.is_file())
    if not files:
        raise FeatureTableError(f"{folder}: no .ply files")
    rows = []
    for path in files:
        points = read_scan(path).points
        try:
            rows.append(FeatureRow(path.name, esf_descriptor(points, cloud_seed(seed, path.name))))
        except PointCloudError as exc:
            raise PointCloudError(f"{path.name}: {exc}") from None
    write_feature_rows(rows, out)
    return rows


def write_feature_rows(rows: Iterable[FeatureRow], out: Path | str) -> None:
    """Write descriptor rows in the recorded layout (values with 9 significant digits).

    Args:
        rows: The rows; each ``features`` must have 640 finite values.
        out: The CSV file to write, atomically: a full disk keeps the previous file whole.

    Raises:
        FeatureTableError: A row has the wrong length or a non-finite value.
        FileAccessError: The file cannot be written (the path and the reason named).
    """
    path = Path(out)
    lines = [",".join((NAME_COLUMN, *FEATURE_COLUMNS, ""))]
    for row in rows:
        values = np.asarray(row.features, dtype=np.float64)
        if values.shape != (ESF_LENGTH,) or not np.isfinite(values).all():
            raise FeatureTableError(
                f"{path}: row {row.name!r}: expected {ESF_LENGTH} finite values, "
                f"got shape {values.shape}"
            )
        lines.append(",".join((row.name, *(f"{v:.9g}" for v in values.tolist()), "")))
    write_atomic(path, "\n".join(lines) + "\n")


def read_features_csv(path: Path | str) -> list[FeatureRow]:
    """Read a descriptor table such as ``real_scans/pcl_esf_sample.csv``.

    Args:
        path: The CSV file.

    Returns:
        The rows in file order (blank lines skipped).

    Raises:
        FeatureTableError: The file cannot be read, the header is not ``Name, Feature1, ...,
            Feature640``, or a row has a missing name, a duplicate name, the wrong number of
            cells or a value that is not a finite number.
    """
    path = Path(path)
    try:
        text = read_text(path, path.name)
    except FileAccessError as error:
        raise FeatureTableError(str(error)) from None
    reader = csv.reader(text.splitlines())
    header = next(reader, None)
    if header is None:
        raise FeatureTableError(f"{path.name}:1: empty file, expected a header line")
    _check_header(_trimmed(header), path.name)
    rows: list[FeatureRow] = []
    first_line: dict[str, int] = {}
    for cells in reader:
        if not any(cell.strip() for cell in cells):
            continue
        row = _row(_trimmed(cells), path.name, reader.line_num)
        if row.name in first_line:
            raise FeatureTableError(
                f"{path.name}:{reader.line_num}: duplicate name {row.name!r} "
                f"(first at line {first_line[row.name]})"
            )
        first_line[row.name] = reader.line_num
        rows.append(row)
    return rows


def _trimmed(cells: list[str]) -> list[str]:
    """The cells without trailing empty ones (the layout ends each line with a comma)."""
    end = len(cells)
    while end > 0 and not cells[end - 1].strip():
        end -= 1
    return cells[:end]


def _check_header(cells: list[str], name: str) -> None:
    """Fail unless the header is ``Name, Feature1, ..., Feature640``."""
    expected = (NAME_COLUMN, *FEATURE_COLUMNS)
    for column, (cell, wanted) in enumerate(zip(cells, expected, strict=False), start=1):
        if cell.strip() != wanted:
            raise FeatureTableError(
                f"{name}:1: column {column}: expected header {wanted!r}, got {cell.strip()!r}"
            )
    if len(cells) != len(expected):
        raise FeatureTableError(
            f"{name}:1: expected {len(expected)} header cells ({NAME_COLUMN}, "
            f"{FEATURE_COLUMNS[0]} ... {FEATURE_COLUMNS[-1]}), got {len(cells)}"
        )


def _row(cells: list[str], name: str, line: int) -> FeatureRow:
    """One data row: a name and 640 finite numbers."""
    if not cells or not cells[0].strip():
        raise FeatureTableError(f"{name}:{line}: column 1 ({NAME_COLUMN}): empty cloud name")
    if len(cells) != ESF_LENGTH + 1:
        raise FeatureTableError(
            f"{name}:{line}: expected {ESF_LENGTH + 1} cells ({NAME_COLUMN} and "
            f"{ESF_LENGTH} features), got {len(cells)}"
        )
    values = np.empty(ESF_LENGTH, dtype=np.float64)
    for i, cell in enumerate(cells[1:]):
        try:
            value = float(cell)
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            raise FeatureTableError(
                f"{name}:{line}: column {i + 2} ({FEATURE_COLUMNS[i]}): expected a finite "
                f"number, got {cell.strip()!r}"
            )
        values[i] = value
    return FeatureRow(cells[0].strip(), values)
