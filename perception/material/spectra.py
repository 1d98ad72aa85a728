"""Spectra in and features out: SCiO exports read into a table, and the derivative features.

Both SCiO layouts of ``../shared/data`` are read: ``scio/everyday_objects.csv`` (object name in
column ``Object Name``, with a ``Material`` column) and ``real_scans/scio_sample.csv`` (name in
``Object``, no material). An export is ``key, value`` metadata lines, a header line, an optional
line of column types (``int, unicode, ...``) and one line per scan; ``spectrum_i + s`` holds the
calibrated reflectance at ``s + i`` nm. ``worlds.scio`` reads only the first layout and keeps no
line numbers, so this reader is separate. Errors name ``file:line:column`` (1-based).

Features follow Erickson et al. (2019, "Classification of household materials via
spectroscopy"): the first derivative of the spectrum along wavelength, here made invariant to
the probe's gain by dividing each scan's derivative by that scan's mean reflectance (an additive
offset already vanishes in the derivative).
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.signal import savgol_filter

from toolsmith.perception.errors import SpectrumError
from toolsmith.worlds.errors import FileAccessError
from toolsmith.worlds.files import decode_text

NAME_COLUMNS: tuple[str, ...] = ("Object Name", "Object")
"""Header cells that may hold the object name, in order of preference."""

DERIVATIVES: tuple[str, ...] = ("savgol", "gradient")
"""Derivative methods: Savitzky-Golay filter, or second-order central differences."""

NORMALISATIONS: tuple[str, ...] = ("mean", "l2", "none")
"""Per-scan normalisations of the derivative: by mean reflectance, to unit L2 norm, or none."""

_SPECTRUM_CELL = re.compile(r"spectrum_(\d+)\s*\+\s*(\d+(?:\.\d+)?)")
_HEADER_SEARCH_LINES = 50
_TYPE_NAMES = frozenset({"int", "unicode", "datetime", "float", "NoneType", "str", "GPS", "bool"})


@dataclass(frozen=True, eq=False)
class ScioTable:
    """The scans of one SCiO export, in file order.

    Attributes:
        source: File name, used in messages.
        wavelengths_nm: (K,) float64, strictly increasing wavelengths in nm.
        object_names: One object name per scan.
        materials: One lower-case material per scan, or None where the file has no material.
        values: (N, K) float64 calibrated reflectance (about 0 to 1, unitless).
        lines: The 1-based file line of each scan.
    """

    source: str
    wavelengths_nm: NDArray[np.float64]
    object_names: tuple[str, ...]
    materials: tuple[str | None, ...]
    values: NDArray[np.float64]
    lines: tuple[int, ...]

    def __post_init__(self) -> None:
        """Check that every per-scan field has one entry per scan and store read-only arrays.

        Raises:
            SpectrumError: If the shapes disagree.
        """
        wavelengths = np.array(self.wavelengths_nm, dtype=np.float64)
        values = np.array(self.values, dtype=np.float64)
        count = len(self.object_names)
        if wavelengths.ndim != 1 or values.shape != (count, wavelengths.size):
            raise SpectrumError(
                f"{self.source}: expected values of shape ({count}, {wavelengths.size}), "
                f"got {values.shape}"
            )
        if not len(self.materials) == len(self.lines) == count:
            raise SpectrumError(
                f"{self.source}: expected one name, material and line per scan of {count}"
            )
        wavelengths.setflags(write=False)
        values.setflags(write=False)
        object.__setattr__(self, "wavelengths_nm", wavelengths)
        object.__setattr__(self, "values", values)

    def __len__(self) -> int:
        return len(self.object_names)

    def objects(self) -> tuple[str, ...]:
        """Return each object name once, in order of first appearance."""
        return tuple(dict.fromkeys(self.object_names))

    def scans_of(self, object_name: str) -> NDArray[np.float64]:
        """Return the (n, K) scans of ``object_name``.

        Raises:
            SpectrumError: If the table has no such object (the known ones are listed).
        """
        rows = [i for i, name in enumerate(self.object_names) if name == object_name]
        if not rows:
            raise SpectrumError(
                f"{self.source}: no scans of {object_name!r} (objects: {', '.join(self.objects())})"
            )
        return np.array(self.values[rows])

    def material_of(self) -> Mapping[str, str | None]:
        """Return object name -> material (None where the file gives none)."""
        return dict(zip(self.object_names, self.materials, strict=True))


def _where(source: str, line: int, column: int | None = None) -> str:
    """Return ``file:line`` or ``file:line:column`` for messages (1-based)."""
    return f"{source}:{line}" if column is None else f"{source}:{line}:{column + 1}"


def _locate_header(rows: Sequence[Sequence[str]], source: str) -> tuple[int, int]:
    """Return (row index, name column) of the header: the first row with a name column."""
    for index, row in enumerate(rows[:_HEADER_SEARCH_LINES]):
        cells = [cell.strip() for cell in row]
        for name in NAME_COLUMNS:
            if name in cells:
                return index, cells.index(name)
    raise SpectrumError(
        f"{source}: no header line with an object-name column "
        f"({' or '.join(repr(n) for n in NAME_COLUMNS)}) in the first {_HEADER_SEARCH_LINES} lines"
    )


def _wavelength_columns(
    header: Sequence[str], source: str, line: int
) -> tuple[list[int], list[float]]:
    """Return the spectrum columns of the header and their wavelengths, in file order."""
    columns: list[int] = []
    wavelengths: list[float] = []
    for column, cell in enumerate(header):
        match = _SPECTRUM_CELL.fullmatch(cell.strip())
        if match is None:
            continue
        wavelength = float(match.group(2)) + float(match.group(1))
        if wavelengths and wavelength <= wavelengths[-1]:
            raise SpectrumError(
                f"{_where(source, line, column)}: {cell.strip()!r}: wavelengths must increase "
                f"(previous {wavelengths[-1]:g} nm, got {wavelength:g} nm)"
            )
        columns.append(column)
        wavelengths.append(wavelength)
    if len(columns) < 2:
        raise SpectrumError(
            f"{_where(source, line)}: expected 'spectrum_<i> + <start nm>' columns, "
            f"found {len(columns)}"
        )
    return columns, wavelengths


def _scan_values(
    row: Sequence[str], header: Sequence[str], columns: Sequence[int], source: str, line: int
) -> NDArray[np.float64]:
    """Return one scan row's spectrum values."""
    if len(row) <= columns[-1]:
        raise SpectrumError(
            f"{_where(source, line)}: expected at least {columns[-1] + 1} columns, got {len(row)}"
        )
    values = np.empty(len(columns), dtype=np.float64)
    for k, column in enumerate(columns):
        cell = row[column].strip()
        try:
            value = float(cell)
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            raise SpectrumError(
                f"{_where(source, line, column)}: column {header[column].strip()!r}: "
                f"expected a finite number, got {cell!r}"
            )
        values[k] = value
    return values


def _text_cell(
    row: Sequence[str], column: int, header: Sequence[str], source: str, line: int
) -> str:
    """Return a required non-empty text cell of a scan row."""
    if len(row) <= column or not row[column].strip():
        raise SpectrumError(
            f"{_where(source, line, column)}: column {header[column].strip()!r}: empty"
        )
    return row[column].strip()


def _is_skippable(row: Sequence[str], outlier_column: int | None) -> bool:
    """Return whether a row after the header is blank, the column types, or a marked outlier."""
    cells = [cell.strip() for cell in row]
    if not any(cells):
        return True
    if set(filter(None, cells)) <= _TYPE_NAMES:
        return True
    return (
        outlier_column is not None
        and outlier_column < len(cells)
        and cells[outlier_column].lower() == "yes"
    )


def read_scio_csv(path: Path) -> ScioTable:
    """Read every scan of a SCiO export, skipping rows marked ``outlier = yes``.

    Args:
        path: The CSV file, in either layout (see the module docstring).

    Returns:
        The scans; ``materials`` holds None throughout when the file has no ``Material`` column.

    Raises:
        SpectrumError: If the file is missing or malformed (``file:line:column`` named).
    """
    source = path.name
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SpectrumError(f"{source}: cannot read: {exc.strerror}") from exc
    try:
        rows = list(csv.reader(io.StringIO(decode_text(data, source), newline="")))
    except FileAccessError as exc:
        raise SpectrumError(str(exc)) from None
    except csv.Error as exc:
        raise SpectrumError(f"{source}: not a text CSV file: {exc}") from exc
    head, name_column = _locate_header(rows, source)
    header = [cell.strip() for cell in rows[head]]
    columns, wavelengths = _wavelength_columns(header, source, head + 1)
    material_column = header.index("Material") if "Material" in header else None
    outlier_column = header.index("outlier") if "outlier" in header else None
    names: list[str] = []
    materials: list[str | None] = []
    scans: list[NDArray[np.float64]] = []
    lines: list[int] = []
    for index in range(head + 1, len(rows)):
        row, line = rows[index], index + 1
        if _is_skippable(row, outlier_column):
            continue
        names.append(_text_cell(row, name_column, header, source, line))
        if material_column is None:
            materials.append(None)
        else:
            materials.append(_text_cell(row, material_column, header, source, line).lower())
        scans.append(_scan_values(row, header, columns, source, line))
        lines.append(line)
    if not scans:
        raise SpectrumError(f"{source}: no scans after the header on line {head + 1}")
    return ScioTable(
        source, np.array(wavelengths), tuple(names), tuple(materials), np.stack(scans), tuple(lines)
    )


@dataclass(frozen=True)
class Preprocessing:
    """How a spectrum becomes features: first derivative, then per-scan normalisation.

    Attributes:
        derivative: One of ``DERIVATIVES``.
        window: Savitzky-Golay window length in samples (odd, > ``polyorder``).
        polyorder: Savitzky-Golay polynomial order (>= 1).
        normalisation: One of ``NORMALISATIONS``.
    """

    derivative: str = "savgol"
    window: int = 11
    polyorder: int = 2
    normalisation: str = "mean"

    def __post_init__(self) -> None:
        """Validate the settings.

        Raises:
            SpectrumError: On an unknown method or an invalid window.
        """
        if self.derivative not in DERIVATIVES:
            raise SpectrumError(
                f"preprocessing: unknown derivative {self.derivative!r} "
                f"(valid: {', '.join(DERIVATIVES)})"
            )
        if self.normalisation not in NORMALISATIONS:
            raise SpectrumError(
                f"preprocessing: unknown normalisation {self.normalisation!r} "
                f"(valid: {', '.join(NORMALISATIONS)})"
            )
        if not (1 <= self.polyorder < self.window and self.window % 2 == 1):
            raise SpectrumError(
                f"preprocessing: expected an odd window > polyorder >= 1, got window "
                f"{self.window}, polyorder {self.polyorder}"
            )

    def to_json(self) -> dict[str, str | int]:
        """Return the settings as a JSON-ready dict."""
        return {
            "derivative": self.derivative,
            "window": self.window,
            "polyorder": self.polyorder,
            "normalisation": self.normalisation,
        }

    @classmethod
    def from_json(cls, data: Mapping[str, object]) -> Preprocessing:
        """Return the settings stored by ``to_json``.

        Raises:
            SpectrumError: If a field is missing or of the wrong type.
        """
        try:
            derivative, normalisation = data["derivative"], data["normalisation"]
            window, polyorder = data["window"], data["polyorder"]
        except KeyError as exc:
            raise SpectrumError(f"preprocessing: missing field {exc.args[0]!r}") from None
        if not (isinstance(derivative, str) and isinstance(normalisation, str)):
            raise SpectrumError("preprocessing: derivative and normalisation must be strings")
        if not (isinstance(window, int) and isinstance(polyorder, int)):
            raise SpectrumError("preprocessing: window and polyorder must be integers")
        return cls(derivative, window, polyorder, normalisation)


def _as_scans(
    values: NDArray[np.float64], wavelengths_nm: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Return ``values`` as a finite (N, K) array matching ``wavelengths_nm``."""
    array = np.asarray(values, dtype=np.float64)
    grid = np.asarray(wavelengths_nm, dtype=np.float64)
    if grid.ndim != 1 or array.ndim not in (1, 2) or array.shape[-1] != grid.size:
        raise SpectrumError(
            f"spectrum: expected values of shape (K,) or (N, K) with K = {grid.size} "
            f"wavelengths, got {array.shape}"
        )
    if not np.all(np.isfinite(array)):
        raise SpectrumError("spectrum: values must be finite")
    return array.reshape(-1, grid.size)


def first_derivative(
    values: NDArray[np.float64], wavelengths_nm: NDArray[np.float64], config: Preprocessing
) -> NDArray[np.float64]:
    """Return dR/dlambda of each scan, the same length as the scan.

    Args:
        values: (K,) or (N, K) float64 reflectance.
        wavelengths_nm: (K,) strictly increasing wavelengths in nm; evenly spaced for
            ``savgol``.
        config: Derivative method and window.

    Returns:
        (N, K) float64 derivative in reflectance per nm (N = 1 for a single scan).

    Raises:
        SpectrumError: On mismatched shapes, non-finite values, too few wavelengths for the
            window, or an uneven grid for ``savgol``.
    """
    scans = _as_scans(values, wavelengths_nm)
    grid = np.asarray(wavelengths_nm, dtype=np.float64)
    steps = np.diff(grid)
    if np.any(steps <= 0.0):
        raise SpectrumError("spectrum: wavelengths_nm must be strictly increasing")
    if config.derivative == "gradient":
        return np.asarray(np.gradient(scans, grid, axis=1, edge_order=2), dtype=np.float64)
    if grid.size < config.window or not np.allclose(steps, steps[0], rtol=1e-6):
        raise SpectrumError(
            f"spectrum: savgol needs an even grid of at least {config.window} wavelengths"
        )
    derivative = savgol_filter(
        scans, config.window, config.polyorder, deriv=1, delta=float(steps[0]), axis=1
    )
    return np.asarray(derivative, dtype=np.float64)


def spectrum_features(
    values: NDArray[np.float64], wavelengths_nm: NDArray[np.float64], config: Preprocessing
) -> NDArray[np.float64]:
    """Return the classifier features of each scan: its normalised first derivative.

    ``mean`` divides a scan's derivative by the scan's mean reflectance, so a gain change of
    the probe leaves the features unchanged; ``l2`` scales each derivative to unit length.

    Args:
        values: (K,) or (N, K) float64 reflectance at ``wavelengths_nm``.
        wavelengths_nm: (K,) wavelengths in nm.
        config: The preprocessing.

    Returns:
        (N, K) float64 features (per nm for ``mean``, unitless for ``l2``).

    Raises:
        SpectrumError: As ``first_derivative``.
    """
    derivative = first_derivative(values, wavelengths_nm, config)
    if config.normalisation == "none":
        return derivative
    if config.normalisation == "mean":
        scale = _as_scans(values, wavelengths_nm).mean(axis=1, keepdims=True)
    else:
        scale = np.linalg.norm(derivative, axis=1, keepdims=True)
    # A black or perfectly flat scan has no shape to normalise; keep it finite.
    return np.asarray(derivative / np.maximum(np.abs(scale), 1e-9), dtype=np.float64)
