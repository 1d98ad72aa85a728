"""Write perception's per-object scores as the authors' five score tables.

A score folder holds ``shape.csv``, ``material_class.csv``, ``pierce.csv``, ``grasp.csv`` and
``magnets.csv`` in the layout of ``../shared/data/robogyver/scores`` (object names end in
``.ply``; the shape table keeps the authors' header cells, trailing spaces included), so the
planner's table reader and ``toolsmith bench real --scores DIR`` take them as they take the
authors' own.

Material fitness, as the authors' table: an action part whose most likely material is not one
suitable for the action (:data:`SUITABLE_MATERIALS`, the paper's table of appropriate materials)
is rejected with ``inf``; otherwise the fitness is the probability that the material is one of
the suitable ones. Pierceable is ``p_pierceable >= 0.5``.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from toolsmith.perception.errors import PerceptionError
from toolsmith.worlds.errors import FileAccessError
from toolsmith.worlds.files import read_text, write_atomic

ACTIONS = ("hit", "scoop", "rake", "screw", "squeegee", "flip")
"""The tool-use actions, in the authors' column order."""

SHAPE_OUTPUTS = (*ACTIONS, "handle")
"""The shape table's columns: p(part suits the action) per action, and p(suits a handle)."""

SUITABLE_MATERIALS: Mapping[str, frozenset[str]] = {
    "hit": frozenset({"metal", "wood"}),
    "screw": frozenset({"plastic", "metal"}),
    "scoop": frozenset({"plastic", "wood", "metal"}),
    "flip": frozenset({"plastic", "wood", "metal"}),
    "rake": frozenset({"plastic", "wood", "metal"}),
    "squeegee": frozenset({"foam"}),
}
"""Action -> materials its action part may be made of (the paper's table)."""

TABLE_FILES = ("shape.csv", "material_class.csv", "pierce.csv", "grasp.csv", "magnets.csv")
"""The five files of a score folder."""

_SHAPE_HEADER = ("obj", "hit ", "scoop ", "rake", "screw", "squeegee", "flip", "handle")


class ScoreTableError(PerceptionError):
    """A score folder cannot be written or a kept table does not cover the objects."""


@dataclass(frozen=True)
class ObjectScores:
    """What perception found out about one object.

    Attributes:
        name: the object's name (without ``.ply``).
        shape: p(part suits the action) for every name in :data:`SHAPE_OUTPUTS`, in [0, 1].
        material_probabilities: material class -> probability (sums to about 1).
        p_pierceable: probability that a screwdriver pierces the object.
        grasps: number of pliers/tongs grasps found on the object's cloud.
        magnets: number of magnets on the object (declared, not sensed).
    """

    name: str
    shape: Mapping[str, float]
    material_probabilities: Mapping[str, float]
    p_pierceable: float
    grasps: int
    magnets: int = 0

    def __post_init__(self) -> None:
        """Check names, ranges and counts."""
        if not self.name or self.name.endswith(".ply"):
            raise ScoreTableError(f"object name {self.name!r}: expected a name without .ply")
        missing = [key for key in SHAPE_OUTPUTS if key not in self.shape]
        if missing:
            raise ScoreTableError(f"{self.name}: shape scores lack {missing}")
        values = [*self.shape.values(), *self.material_probabilities.values(), self.p_pierceable]
        if not all(0.0 <= v <= 1.0 for v in values):
            raise ScoreTableError(f"{self.name}: probabilities must lie in [0, 1]")
        if not self.material_probabilities:
            raise ScoreTableError(f"{self.name}: no material probabilities")
        if self.grasps < 0 or self.magnets < 0:
            raise ScoreTableError(f"{self.name}: negative grasp or magnet count")

    @property
    def material(self) -> str:
        """The most likely material."""
        return max(self.material_probabilities, key=lambda m: self.material_probabilities[m])


def material_fitness(scores: ObjectScores, action: str) -> float:
    """The material-table value of an action part for ``action`` (``inf`` is a reject)."""
    suitable = SUITABLE_MATERIALS[action]
    if scores.material not in suitable:
        return math.inf
    return sum(p for m, p in scores.material_probabilities.items() if m in suitable)


def _cell(value: float) -> str:
    """A number as the authors write it (``inf`` for a reject)."""
    return "inf" if math.isinf(value) else f"{value:.9g}"


def _rows(table: str, objects: Sequence[ObjectScores]) -> list[list[str]]:
    """The header and rows of one table."""
    if table == "shape.csv":
        head = list(_SHAPE_HEADER)
        body = [[o.name, *(_cell(o.shape[k]) for k in SHAPE_OUTPUTS)] for o in objects]
    elif table == "material_class.csv":
        head = ["obj", *ACTIONS]
        body = [[o.name, *(_cell(material_fitness(o, a)) for a in ACTIONS)] for o in objects]
    elif table == "pierce.csv":
        head = ["obj", "pierce"]
        body = [[o.name, str(int(o.p_pierceable >= 0.5))] for o in objects]
    elif table == "grasp.csv":
        head = ["Name", "Grasp"]
        body = [[o.name, str(o.grasps)] for o in objects]
    else:
        head = ["Name", "magnets"]
        body = [[o.name, str(o.magnets)] for o in objects]
    return [head, *([f"{row[0]}.ply", *row[1:]] for row in body)]


def _kept_names(path: Path) -> set[str]:
    """The object names (without ``.ply``) in the first column of a kept table."""
    if not path.is_file():
        raise ScoreTableError(f"--from: {path}: no such file")
    try:
        rows = list(csv.reader(read_text(path).splitlines()))
    except FileAccessError as exc:
        raise ScoreTableError(f"--from: {exc}") from None
    names = {row[0].strip() for row in rows[1:] if row}
    return {n[:-4] if n.lower().endswith(".ply") else n for n in names}


def write_score_tables(
    out_dir: Path,
    objects: Sequence[ObjectScores],
    keep_from: Path | None = None,
    keep: Sequence[str] = (),
) -> list[Path]:
    """Write the five tables for ``objects`` into ``out_dir`` (created if needed).

    Args:
        out_dir: the score folder to write.
        objects: one entry per object, written in this order.
        keep_from: another score folder whose tables named in ``keep`` are copied instead of
            written from ``objects`` (e.g. the authors' material tables).
        keep: file names from :data:`TABLE_FILES` to copy from ``keep_from``.

    Returns:
        The five paths written.

    Raises:
        ScoreTableError: on an unknown table name, a kept table missing some objects, or
            duplicate object names.
    """
    names = [o.name for o in objects]
    if len(set(names)) != len(names):
        raise ScoreTableError("duplicate object names in the scores")
    unknown = [t for t in keep if t not in TABLE_FILES]
    if unknown:
        raise ScoreTableError(f"--keep: unknown tables {unknown} (known: {', '.join(TABLE_FILES)})")
    if keep and keep_from is None:
        raise ScoreTableError("--keep needs --from DIR")
    for table in keep:
        assert keep_from is not None
        lacking = sorted(set(names) - _kept_names(keep_from / table))
        if lacking:
            raise ScoreTableError(f"--from: {keep_from / table} lacks objects {lacking}")
    written = []
    for table in TABLE_FILES:
        path = out_dir / table
        if table in keep:
            assert keep_from is not None
            write_atomic(path, (keep_from / table).read_bytes())  # copied byte for byte
        else:
            text = io.StringIO(newline="")
            csv.writer(text, lineterminator="\n").writerows(_rows(table, objects))
            write_atomic(path, text.getvalue())
        written.append(path)
    return written


def read_magnets(path: Path, names: Sequence[str]) -> dict[str, int]:
    """Read a ``Name,magnets`` table (the layout :func:`write_score_tables` writes).

    Args:
        path: The CSV: a ``Name,magnets`` header, then one object per row (``.ply`` optional).
        names: The objects it must cover.

    Returns:
        Object name (without ``.ply``) -> declared magnet count.

    Raises:
        PerceptionError: The file is unreadable, lacks the header, has a bad or negative count,
            or misses an object of ``names`` (file and line named).
    """
    try:
        rows = list(csv.reader(read_text(path).splitlines()))
    except FileAccessError as exc:
        raise PerceptionError(str(exc)) from None
    if not rows or [c.strip().lower() for c in rows[0][:2]] != ["name", "magnets"]:
        raise PerceptionError(f"{path}:1: expected the header Name,magnets")
    counts: dict[str, int] = {}
    for line, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        name = row[0].strip().removesuffix(".ply")
        try:
            counts[name] = int(row[1])
        except IndexError:
            raise PerceptionError(f"{path}:{line}: expected a magnet count for {name}") from None
        except ValueError:
            raise PerceptionError(
                f"{path}:{line}: magnets: expected a magnet count for {name} (a whole number "
                f">= 0), got {row[1].strip()!r}"
            ) from None
        if counts[name] < 0:
            raise PerceptionError(f"{path}:{line}: negative magnet count for {name}")
    missing = [n for n in names if n not in counts]
    if missing:
        raise PerceptionError(f"{path}: no magnet count for {', '.join(missing)}")
    return counts
