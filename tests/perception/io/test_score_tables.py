"""Perception's score tables are the authors' five CSVs, read back by the planner unchanged."""

from __future__ import annotations

import errno
import math
from pathlib import Path

import pytest

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.io.score_tables import (
    SHAPE_OUTPUTS,
    TABLE_FILES,
    ObjectScores,
    ScoreTableError,
    material_fitness,
    read_magnets,
    write_score_tables,
)
from toolsmith.planner.score_table import TableScoreSource
from toolsmith.worlds import files as files_module
from toolsmith.worlds.errors import FileAccessError


def _scores(
    name: str, material: str, p_pierce: float, grasps: int, magnets: int = 0
) -> ObjectScores:
    shape = {key: 0.1 + 0.1 * i for i, key in enumerate(SHAPE_OUTPUTS)}
    probabilities = {m: 0.02 for m in ("plastic", "wood", "metal", "foam", "paper", "ceramic")}
    probabilities[material] = 0.9
    return ObjectScores(name, shape, probabilities, p_pierce, grasps, magnets)


def test_material_fitness_rejects_unsuitable_and_sums_suitable_probabilities() -> None:
    metal = _scores("coin", "metal", 0.1, 3)
    assert material_fitness(metal, "hit") == pytest.approx(0.92)  # metal + wood
    assert material_fitness(metal, "screw") == pytest.approx(0.92)  # plastic + metal
    assert math.isinf(material_fitness(metal, "squeegee"))
    foam = _scores("sponge", "foam", 0.95, 0)
    assert material_fitness(foam, "squeegee") == pytest.approx(0.9)
    assert all(math.isinf(material_fitness(foam, a)) for a in ("hit", "scoop", "flip"))


def test_tables_round_trip_through_the_planner_reader(tmp_path: Path) -> None:
    objects = [_scores("coin", "metal", 0.1, 3, 2), _scores("sponge", "foam", 0.95, 0)]
    written = write_score_tables(tmp_path, objects)
    assert [p.name for p in written] == list(TABLE_FILES)
    shape_lines = (tmp_path / "shape.csv").read_text().splitlines()
    assert shape_lines[0] == "obj,hit ,scoop ,rake,screw,squeegee,flip,handle"
    assert shape_lines[1].startswith("coin.ply,0.1,")
    source = TableScoreSource(tmp_path)
    assert source.names == ["coin", "sponge"]
    coin, sponge = source.features("coin"), source.features("sponge")
    assert coin.shape["hit"] == pytest.approx(0.1) and coin.handle == pytest.approx(0.7)
    assert coin.material["hit"] == pytest.approx(0.92) and coin.material["squeegee"] == -math.inf
    assert not coin.pierceable and sponge.pierceable
    assert (coin.grasps, coin.magnets, sponge.grasps) == (3, 2, 0)


def test_kept_tables_are_copied_and_must_cover_the_objects(tmp_path: Path) -> None:
    other = tmp_path / "other"
    write_score_tables(other, [_scores("coin", "wood", 0.0, 1)])
    out = tmp_path / "out"
    write_score_tables(out, [_scores("coin", "metal", 0.1, 3)], other, ["material_class.csv"])
    assert (out / "material_class.csv").read_text() == (other / "material_class.csv").read_text()
    assert (out / "grasp.csv").read_text().splitlines()[1] == "coin.ply,3"
    with pytest.raises(ScoreTableError, match=r"material_class.csv lacks objects \['sponge'\]"):
        write_score_tables(out, [_scores("sponge", "foam", 1.0, 0)], other, ["material_class.csv"])
    with pytest.raises(ScoreTableError, match="--keep: unknown tables"):
        write_score_tables(out, [], other, ["colour.csv"])


def test_bad_scores_are_refused() -> None:
    with pytest.raises(ScoreTableError, match=r"without \.ply"):
        _scores("coin.ply", "metal", 0.1, 0)
    with pytest.raises(ScoreTableError, match=r"in \[0, 1\]"):
        _scores("coin", "metal", 1.5, 0)
    with pytest.raises(ScoreTableError, match="negative grasp"):
        _scores("coin", "metal", 0.1, -1)


def test_read_magnets_reads_what_write_score_tables_writes(tmp_path: Path) -> None:
    objects = [_scores("coin", "metal", 0.1, 0, magnets=2), _scores("cup", "plastic", 0.1, 0)]
    write_score_tables(tmp_path, objects)
    assert read_magnets(tmp_path / "magnets.csv", ["coin", "cup"]) == {"coin": 2, "cup": 0}


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("Object,count\n", r":1: expected the header Name,magnets"),
        ("Name,magnets\ncoin.ply,x\n", r":2: magnets: expected a magnet count for coin .*'x'"),
        ("Name,magnets\ncoin.ply,-1\n", r":2: negative magnet count for coin"),
        ("Name,magnets\ncoin.ply,0.5\n", r":2: magnets: expected a magnet count for coin .*'0\.5'"),
        ("Name,magnets\ncoin.ply,nan\n", r":2: magnets: expected a magnet count for coin .*'nan'"),
        ("Name,magnets\ncoin.ply,1\n", r"no magnet count for cup"),
    ],
)
def test_read_magnets_names_the_bad_line(tmp_path: Path, text: str, pattern: str) -> None:
    path = tmp_path / "magnets.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(PerceptionError, match=pattern):
        read_magnets(path, ["coin", "cup"])


def test_a_kept_table_is_copied_byte_for_byte(tmp_path: Path) -> None:
    other = tmp_path / "other"
    write_score_tables(other, [_scores("coin", "wood", 0.0, 1)])
    kept = other / "pierce.csv"
    kept.write_bytes(b"\xef\xbb\xbf" + kept.read_bytes().replace(b"\n", b"\r\n"))
    out = tmp_path / "out"
    write_score_tables(out, [_scores("coin", "metal", 0.1, 3)], other, ["pierce.csv"])
    assert (out / "pierce.csv").read_bytes() == kept.read_bytes()


def test_a_full_disk_keeps_every_previous_table_and_leaves_no_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    write_score_tables(tmp_path, [_scores("coin", "metal", 0.1, 3)])
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}

    def full_disk(*args: object) -> int:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(files_module.os, "write", full_disk)
    with pytest.raises(FileAccessError, match=r"shape\.csv: the disk is full"):
        write_score_tables(tmp_path, [_scores("sponge", "foam", 0.95, 0)])
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_read_magnets_names_a_bad_byte_and_accepts_a_byte_order_mark(tmp_path: Path) -> None:
    path = tmp_path / "magnets.csv"
    path.write_bytes(b"Name,magnets\ncoin.ply,1\ncup\xff.ply,0\n")
    with pytest.raises(
        PerceptionError, match=r"magnets\.csv: not UTF-8 text: byte 0xff at byte offset 27"
    ):
        read_magnets(path, ["coin"])
    path.write_bytes(b"\xef\xbb\xbfName,magnets\ncoin.ply,1\n")
    assert read_magnets(path, ["coin"]) == {"coin": 1}


def test_a_nan_probability_is_refused() -> None:
    with pytest.raises(PerceptionError, match=r"coin: probabilities must lie in \[0, 1\]"):
        _scores("coin", "metal", math.nan, 0)
