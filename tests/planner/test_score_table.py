"""Tests of planner.score_table: the authors' real tables, the embedded ones, and bad tables."""

from __future__ import annotations

import math
import re
import shutil
from pathlib import Path

import pytest

from toolsmith.planner.data import DEFAULT_SCORES
from toolsmith.planner.errors import ScoreError
from toolsmith.planner.feature_score import TOOLS
from toolsmith.planner.score_table import TABLES, TableScoreSource, object_name, read_table

EMBEDDED = DEFAULT_SCORES


def test_real_tables_have_58_objects(real_scores: Path) -> None:
    source = TableScoreSource(real_scores)
    assert len(source.names) == 58
    assert len(set(source.names)) == 58
    assert not any(name.endswith(".ply") for name in source.names)
    assert {"tongs", "pliers", "screwdriver_large", "metal_square"} <= set(source.names)
    for name in source.names:
        features = source.features(name)
        assert features.name == name
        assert set(features.shape) == set(TOOLS)
        assert set(features.material) == set(TOOLS)


def test_real_header_with_trailing_spaces(real_scores: Path) -> None:
    header = (real_scores / "shape.csv").read_text(encoding="utf-8").splitlines()[0]
    assert "hit ," in header  # the authors' header really carries the spaces
    table = read_table(real_scores / "shape.csv", ("hit", "scoop", "handle"))
    assert set(table["hotdog"]) == {"hit", "scoop", "handle"}
    assert table["hotdog"]["hit"] == pytest.approx(0.520369181)
    assert table["hotdog"]["scoop"] == pytest.approx(0.48953909)


def test_real_inf_material_is_minus_infinity(real_scores: Path) -> None:
    raw = read_table(real_scores / "material_class.csv", TOOLS)
    assert raw["metal_hair_clip"] == dict.fromkeys(TOOLS, math.inf)
    source = TableScoreSource(real_scores)
    clip = source.features("metal_hair_clip")
    assert all(value == -math.inf for value in clip.material.values())
    comb = source.features("wood_spread_tooth")
    assert comb.material["squeegee"] == -math.inf
    assert comb.material["hit"] == pytest.approx(0.93955296)


def test_real_attachment_columns(real_scores: Path) -> None:
    source = TableScoreSource(real_scores)
    assert source.features("tongs").attachment == "grasp"
    assert source.features("screwdriver_large").attachment == "pierce"
    assert source.features("blue_cup").grasps == 1
    assert source.features("blue_cup").magnets == 0
    assert source.features("wood_spread_tooth").pierceable is False
    assert source.features("tongs") is source.features("tongs")


def test_embedded_tables() -> None:
    source = TableScoreSource(EMBEDDED)
    assert len(source.names) == 10
    lid = source.features("plastic_lid")
    assert 0.0 <= lid.shape["flip"] <= 1.0
    assert source.features("kitchen_tongs").attachment == "grasp"


def test_object_name() -> None:
    assert object_name(" tongs.ply ") == "tongs"
    assert object_name("Tongs.PLY") == "Tongs"
    assert object_name("plyboard") == "plyboard"


@pytest.fixture
def tables(tmp_path: Path) -> Path:
    folder = tmp_path / "scores"
    shutil.copytree(EMBEDDED, folder)
    return folder


def rewrite(path: Path, old: str, new: str) -> None:
    text = path.read_text(encoding="utf-8")
    assert old in text
    path.write_text(text.replace(old, new, 1), encoding="utf-8")


def test_unknown_object(tables: Path) -> None:
    source = TableScoreSource(tables)
    expected = re.escape(f"{tables / 'shape.csv'}: no row for object 'unicorn'")
    with pytest.raises(ScoreError, match=expected):
        source.features("unicorn")


def test_missing_folder(tmp_path: Path) -> None:
    with pytest.raises(ScoreError, match=re.escape(f"{tmp_path / 'nope'}: no such score folder")):
        TableScoreSource(tmp_path / "nope")


@pytest.mark.parametrize("table", TABLES)
def test_missing_file(tables: Path, table: str) -> None:
    (tables / table).unlink()
    with pytest.raises(ScoreError, match=re.escape(f"{tables / table}: no such file")):
        TableScoreSource(tables)


def test_missing_column(tables: Path) -> None:
    rewrite(tables / "shape.csv", "flip,handle", "flip,grip")
    expected = re.escape(f"{tables / 'shape.csv'}:1: missing column 'handle' (header: obj, hit")
    with pytest.raises(ScoreError, match=expected):
        TableScoreSource(tables)


def test_bad_number_names_file_line_and_column(tables: Path) -> None:
    path = tables / "grasp.csv"
    lines = path.read_text(encoding="utf-8").splitlines()
    name = lines[2].split(",")[0]
    lines[2] = f"{name},lots"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    header = lines[0].split(",")[1].strip().lower()
    expected = re.escape(f"{path}:3: {header}: expected a whole count >= 0, got 'lots'")
    with pytest.raises(ScoreError, match=expected):
        TableScoreSource(tables)


def test_duplicate_object(tmp_path: Path) -> None:
    path = tmp_path / "pierce.csv"
    path.write_text("obj,pierce\na.ply,1\nb.ply,0\na,0\n", encoding="utf-8")
    with pytest.raises(ScoreError, match=re.escape(f"{path}:4: object 'a' appears twice")):
        read_table(path, ("pierce",))


def test_short_row(tmp_path: Path) -> None:
    path = tmp_path / "pierce.csv"
    path.write_text("obj,pierce\na.ply\n", encoding="utf-8")
    with pytest.raises(ScoreError, match=re.escape(f"{path}:2: expected 2 cells, got 1")):
        read_table(path, ("pierce",))


def test_empty_table(tmp_path: Path) -> None:
    path = tmp_path / "pierce.csv"
    path.write_text("", encoding="utf-8")
    with pytest.raises(ScoreError, match=re.escape(f"{path}: empty file, expected a header row")):
        read_table(path, ("pierce",))


def test_crlf_bom_spaces_and_blank_lines(tmp_path: Path) -> None:
    path = tmp_path / "shape.csv"
    text = "\ufeffobj , Hit ,handle \r\n a.ply , 0.5 , inf\r\n\r\nb,1,0\r\n"
    path.write_text(text, encoding="utf-8")
    table = read_table(path, ("hit", "handle"))
    assert table == {"a": {"hit": 0.5, "handle": math.inf}, "b": {"hit": 1.0, "handle": 0.0}}


def test_out_of_range_shape_score(tables: Path) -> None:
    path = tables / "shape.csv"
    lines = path.read_text(encoding="utf-8").splitlines()
    cells = lines[1].split(",")
    cells[1] = "1.5"
    lines[1] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    expected = f"{path}:2: hit: expected a probability in [0, 1], got '1.5'"
    with pytest.raises(ScoreError, match=re.escape(expected)):
        TableScoreSource(tables)


def _set_cell(path: Path, line: int, column: int, value: str) -> None:
    """Replace one cell (0-based column) of a CSV line (1-based) in place."""
    lines = path.read_text(encoding="utf-8").splitlines()
    cells = lines[line - 1].split(",")
    cells[column] = value
    lines[line - 1] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


@pytest.mark.parametrize(
    ("table", "column", "value", "expected"),
    [
        ("pierce.csv", "pierce", "nan", "expected 0 or 1, got 'nan'"),
        ("pierce.csv", "pierce", "0.5", "expected 0 or 1, got '0.5'"),
        ("pierce.csv", "pierce", "2", "expected 0 or 1, got '2'"),
        ("magnets.csv", "magnets", "0.5", "expected a whole count >= 0, got '0.5'"),
        ("magnets.csv", "magnets", "-1", "expected a whole count >= 0, got '-1'"),
        ("magnets.csv", "magnets", "inf", "expected a whole count >= 0, got 'inf'"),
        ("grasp.csv", "grasp", "nan", "expected a whole count >= 0, got 'nan'"),
        ("grasp.csv", "grasp", "1.25", "expected a whole count >= 0, got '1.25'"),
        ("shape.csv", "handle", "nan", "expected a probability in [0, 1], got 'nan'"),
        ("shape.csv", "handle", "-0.1", "expected a probability in [0, 1], got '-0.1'"),
        ("shape.csv", "flip", "inf", "expected a probability in [0, 1], got 'inf'"),
        ("material_class.csv", "flip", "nan", "expected a fitness in [0, 1] or inf"),
        (
            "material_class.csv",
            "hit",
            "1.2",
            "expected a fitness in [0, 1] or inf (unsuitable), got '1.2'",
        ),
    ],
)
def test_a_cell_outside_its_tables_values_names_file_line_and_column(
    tables: Path, table: str, column: str, value: str, expected: str
) -> None:
    path = tables / table
    header = [
        c.strip().lower() for c in path.read_text(encoding="utf-8").splitlines()[0].split(",")
    ]
    _set_cell(path, 3, header.index(column), value)
    with pytest.raises(ScoreError, match=re.escape(f"{path}:3: {column}: {expected}")):
        TableScoreSource(tables)


def test_whole_counts_and_inf_fitness_are_accepted(tables: Path) -> None:
    header = (tables / "grasp.csv").read_text(encoding="utf-8").splitlines()
    name = object_name(header[2].split(",")[0])
    _set_cell(tables / "grasp.csv", 3, 1, "3")
    _set_cell(tables / "magnets.csv", 3, 1, "2.0")
    features = TableScoreSource(tables).features(name)
    assert (features.grasps, features.magnets) == (3, 2)


def test_a_table_with_a_bad_byte_names_the_file_and_byte_offset(tables: Path) -> None:
    path = tables / "pierce.csv"
    data = path.read_bytes()
    at = data.index(b"\n") + 1
    path.write_bytes(data[:at] + b"\x80" + data[at:])
    expected = f"{path}: not UTF-8 text: byte 0x80 at byte offset {at}"
    with pytest.raises(ScoreError, match=re.escape(expected)):
        TableScoreSource(tables)
