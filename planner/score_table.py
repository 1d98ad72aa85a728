"""The feature-score source read from the authors' per-object CSV tables.

A score folder holds ``shape.csv``, ``material_class.csv``, ``pierce.csv``, ``grasp.csv`` and
``magnets.csv`` (format in ``../shared/data/README.md``). Object names may end in ``.ply``,
which is stripped; header cells may carry spaces; ``inf`` in the material table marks an
unsuitable material. Every cell is checked as a value of its table's :class:`CellKind`: shape
scores are probabilities in [0, 1], material fitness lies in [0, 1] or is ``inf``, ``pierce`` is
0 or 1, grasp and magnet counts are whole numbers >= 0 (``nan`` passes none of them). Errors
name the file, the line and the field.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from toolsmith.planner.errors import PlannerError, ScoreError
from toolsmith.planner.feature_score import TOOLS, ObjectFeatures
from toolsmith.planner.files import read_text

TABLES = ("shape.csv", "material_class.csv", "pierce.csv", "grasp.csv", "magnets.csv")


@dataclass(frozen=True)
class CellKind:
    """What the cells of a score table must hold.

    Attributes:
        expected: The values in words, for messages (``0 or 1``).
        accepts: Whether a parsed cell is one of them (``nan`` is never accepted).
    """

    expected: str
    accepts: Callable[[float], bool]


ANY_NUMBER = CellKind("a number", lambda v: not math.isnan(v))
"""Any number, ``inf`` included (a table of no declared meaning)."""

PROBABILITY = CellKind("a probability in [0, 1]", lambda v: 0.0 <= v <= 1.0)
"""A shape score."""

FITNESS = CellKind(
    "a fitness in [0, 1] or inf (unsuitable)", lambda v: math.isinf(v) or 0.0 <= v <= 1.0
)
"""A material fitness; ``inf`` marks an unsuitable material."""

FLAG = CellKind("0 or 1", lambda v: v in (0.0, 1.0))
"""A yes/no column (pierceable)."""

COUNT = CellKind("a whole count >= 0", lambda v: math.isfinite(v) and v >= 0 and v == int(v))
"""A number of grasps or magnets."""


def object_name(cell: str) -> str:
    """Return an object name without surrounding spaces and a ``.ply`` suffix."""
    name = cell.strip()
    return name[:-4] if name.lower().endswith(".ply") else name


def _number(value: str, where: str, kind: CellKind = ANY_NUMBER) -> float:
    """Parse a table cell as a value of ``kind``, or raise naming the cell."""
    try:
        number = float(value.strip())
    except ValueError:
        number = math.nan
    if not kind.accepts(number):
        raise ScoreError(f"{where}: expected {kind.expected}, got {value.strip()!r}")
    return number


def read_table(
    path: Path, columns: tuple[str, ...], kind: CellKind = ANY_NUMBER
) -> dict[str, dict[str, float]]:
    """Read one score table: object -> column -> value.

    Args:
        path: The CSV file (UTF-8, a byte-order mark allowed); its first column names the object.
        columns: Columns that must be present (compared without spaces, case-insensitively).
        kind: What every cell of those columns must hold.

    Raises:
        ScoreError: The file is missing or not UTF-8, lacks a column, or has a bad cell (file,
            line and column named).

    """
    if not path.exists():
        raise ScoreError(f"{path}: no such file (a score folder needs {', '.join(TABLES)})")
    try:
        text = read_text(path)
    except PlannerError as exc:
        raise ScoreError(str(exc)) from None
    rows = list(csv.reader(text.splitlines()))
    if not rows:
        raise ScoreError(f"{path}: empty file, expected a header row")
    header = [cell.strip().lower() for cell in rows[0]]
    index = {}
    for column in columns:
        if column.lower() not in header[1:]:
            raise ScoreError(f"{path}:1: missing column {column!r} (header: {', '.join(header)})")
        index[column] = header.index(column.lower())
    table: dict[str, dict[str, float]] = {}
    for line, row in enumerate(rows[1:], start=2):
        if not row or not "".join(row).strip():
            continue
        if len(row) < len(header):
            raise ScoreError(f"{path}:{line}: expected {len(header)} cells, got {len(row)}")
        name = object_name(row[0])
        if name in table:
            raise ScoreError(f"{path}:{line}: object {name!r} appears twice")
        table[name] = {
            c: _number(row[i], f"{path}:{line}: {header[i]}", kind) for c, i in index.items()
        }
    return table


class TableScoreSource:
    """Feature scores from a folder of the authors' tables.

    Args:
        folder: The folder with the five CSV files.

    Raises:
        ScoreError: A table is missing or malformed, or the tables list different objects.

    """

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise ScoreError(f"{self.folder}: no such score folder")
        self._shape = read_table(self.folder / "shape.csv", (*TOOLS, "handle"), PROBABILITY)
        self._material = read_table(self.folder / "material_class.csv", TOOLS, FITNESS)
        self._pierce = read_table(self.folder / "pierce.csv", ("pierce",), FLAG)
        self._grasp = read_table(self.folder / "grasp.csv", ("grasp",), COUNT)
        self._magnets = read_table(self.folder / "magnets.csv", ("magnets",), COUNT)
        self._cache: dict[str, ObjectFeatures] = {}

    @property
    def names(self) -> list[str]:
        """Objects with a shape score, in table order."""
        return list(self._shape)

    def _lookup(
        self, table: Mapping[str, dict[str, float]], file: str, name: str
    ) -> dict[str, float]:
        """Return the row of ``name`` in one table, or raise naming the file."""
        if name not in table:
            raise ScoreError(f"{self.folder / file}: no row for object {name!r}")
        return table[name]

    def features(self, name: str) -> ObjectFeatures:
        """Return the features of ``name`` from the five tables.

        Raises:
            ScoreError: A table has no row for the object.

        """
        if name in self._cache:
            return self._cache[name]
        shape = self._lookup(self._shape, "shape.csv", name)
        material = self._lookup(self._material, "material_class.csv", name)
        features = ObjectFeatures(
            name=name,
            shape={tool: shape[tool] for tool in TOOLS},
            handle=shape["handle"],
            # The authors write ``inf`` for an unsuitable material: a hard reject.
            material={t: (-math.inf if math.isinf(v) else v) for t, v in material.items()},
            pierceable=self._lookup(self._pierce, "pierce.csv", name)["pierce"] > 0,
            grasps=int(self._lookup(self._grasp, "grasp.csv", name)["grasp"]),
            magnets=int(self._lookup(self._magnets, "magnets.csv", name)["magnets"]),
        )
        self._cache[name] = features
        return features
