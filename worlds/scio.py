"""Reader of SCiO spectrometer exports such as ``../shared/data/scio/everyday_objects.csv``.

An export starts with ``key, value`` metadata lines, then a header line (``Object Name`` or
``Object``, ``Material``, ``outlier``, ``spectrum_0 + 740`` ... ``spectrum_330 + 740``, then raw
``wr_raw_*`` and ``sample_raw_*`` columns that are ignored), an optional line of column types
(``int, unicode, ...``) and one line per scan. ``spectrum_i + s`` is the calibrated reflectance
(about 0 to 1) at ``s + i`` nm. Errors name the file and its 1-based line.
"""

from __future__ import annotations

import csv
import io
import math
import re
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.files import decode_text

SCIO_WAVELENGTHS_NM: NDArray[np.float64] = np.arange(740.0, 1071.0, 1.0)
"""The (331,) SCiO wavelengths in nm: 740 to 1070 at 1 nm."""

_SPECTRUM_COLUMN = re.compile(r"spectrum_(\d+) \+ (\d+)")
_NAME_COLUMNS = ("Object Name", "Object")
_HEADER_SEARCH_LINES = 50
_TYPE_NAMES = frozenset({"int", "unicode", "datetime", "float", "NoneType", "str", "GPS", "bool"})

ScanLibrary = dict[str, list[tuple[str, NDArray[np.float64]]]]
"""Material -> one ``(object name, (331,) reflectance)`` entry per scan, in file order."""


def _is_type_row(row: list[str]) -> bool:
    """Return whether ``row`` is the export's line of column types (``int, unicode, ...``)."""
    cells = {cell.strip() for cell in row if cell.strip()}
    return bool(cells) and cells <= _TYPE_NAMES


def _find_header(rows: list[list[str]], name: str) -> int:
    """Return the index of the header row (the first with a name and a Material column)."""
    for index, row in enumerate(rows[:_HEADER_SEARCH_LINES]):
        cells = [cell.strip() for cell in row]
        if "Material" in cells and any(column in cells for column in _NAME_COLUMNS):
            return index
    raise ScenarioError(
        f"{name}: no header line with 'Object Name' and 'Material' in the first "
        f"{_HEADER_SEARCH_LINES} lines"
    )


def _spectrum_columns(header: list[str], name: str, line: int) -> list[int]:
    """Return the column indices of the 331 calibrated spectrum values, in wavelength order."""
    found: list[tuple[float, int]] = []
    for column, cell in enumerate(header):
        match = _SPECTRUM_COLUMN.fullmatch(cell.strip())
        if match:
            found.append((float(match.group(2)) + float(match.group(1)), column))
    wavelengths = np.array([w for w, _ in sorted(found)])
    if wavelengths.shape != SCIO_WAVELENGTHS_NM.shape or not np.allclose(
        wavelengths, SCIO_WAVELENGTHS_NM
    ):
        span = f"{wavelengths[0]:.0f}-{wavelengths[-1]:.0f} nm" if found else "none"
        raise ScenarioError(
            f"{name}:{line}: expected 331 'spectrum_i + 740' columns for 740-1070 nm, "
            f"got {len(found)} ({span})"
        )
    return [column for _, column in sorted(found)]


def _parse_values(row: list[str], columns: list[int], name: str, line: int) -> NDArray[np.float64]:
    """Return the spectrum values of one scan row."""
    if len(row) <= columns[-1]:
        raise ScenarioError(f"{name}:{line}: expected {columns[-1] + 1} columns, got {len(row)}")
    values = np.empty(len(columns))
    for k, column in enumerate(columns):
        try:
            values[k] = float(row[column])
        except ValueError:
            raise ScenarioError(
                f"{name}:{line}: spectrum value {k} ({740 + k} nm): expected a number, "
                f"got {row[column]!r}"
            ) from None
        if not math.isfinite(values[k]):
            raise ScenarioError(f"{name}:{line}: spectrum value {k}: not finite")
    return values


def _read_rows(path: Path) -> list[list[str]]:
    """Return the CSV rows of ``path``."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ScenarioError(f"{path.name}: cannot read: {exc.strerror}") from exc
    text = decode_text(data, path.name)
    try:
        return list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise ScenarioError(f"{path.name}: not a CSV file: {exc}") from None


def load_scio_scans(path: Path) -> ScanLibrary:
    """Load every non-outlier scan of a SCiO export, grouped by material.

    Args:
        path: The CSV file.

    Returns:
        Material (lower case) -> ``(object name, values)`` per scan; values are (331,) float64
        reflectances at ``SCIO_WAVELENGTHS_NM``.

    Raises:
        ScenarioError: If the file is missing or malformed (file and line named).
    """
    rows = _read_rows(path)
    head = _find_header(rows, path.name)
    header = [cell.strip() for cell in rows[head]]
    name_col = next(header.index(c) for c in _NAME_COLUMNS if c in header)
    material_col = header.index("Material")
    outlier_col = header.index("outlier") if "outlier" in header else None
    columns = _spectrum_columns(header, path.name, head + 1)
    library: ScanLibrary = {}
    for index in range(head + 1, len(rows)):
        row, line = rows[index], index + 1
        if not any(cell.strip() for cell in row) or _is_type_row(row):
            continue
        if len(row) <= max(name_col, material_col):
            raise ScenarioError(
                f"{path.name}:{line}: expected {len(header)} columns, got {len(row)}"
            )
        if outlier_col is not None and row[outlier_col].strip().lower() == "yes":
            continue
        material, obj = row[material_col].strip().lower(), row[name_col].strip()
        if not material or not obj:
            raise ScenarioError(f"{path.name}:{line}: empty object name or material")
        library.setdefault(material, []).append((obj, _parse_values(row, columns, path.name, line)))
    if not library:
        raise ScenarioError(f"{path.name}: no scans after the header on line {head + 1}")
    return library
