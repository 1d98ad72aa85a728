from __future__ import annotations

import errno
import shutil
from pathlib import Path

import numpy as np
import pytest

from toolsmith.perception.errors import FeatureTableError, PlyFormatError
from toolsmith.perception.io.esf_csv import (
    FEATURE_COLUMNS,
    FeatureRow,
    read_features_csv,
    write_feature_rows,
    write_features_csv,
)
from toolsmith.perception.io.ply import write_ply
from toolsmith.worlds import files as files_module
from toolsmith.worlds.errors import FileAccessError

HEADER = ",".join(["Name", *FEATURE_COLUMNS, ""])


def _clouds(folder: Path) -> Path:
    rng = np.random.default_rng(0)
    folder.mkdir()
    write_ply(folder / "b_box.ply", rng.uniform(-1, 1, (300, 3)) * [0.1, 0.05, 0.02])
    sphere = rng.normal(size=(250, 3))
    write_ply(folder / "a_ball.ply", sphere / np.linalg.norm(sphere, axis=1, keepdims=True), True)
    (folder / "notes.txt").write_text("not a cloud")
    return folder


def _row_text(name: str, values: list[str]) -> str:
    return ",".join([name, *values, ""])


def _table(tmp_path: Path, *lines: str) -> Path:
    path = tmp_path / "table.csv"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_write_then_read_round_trip(tmp_path: Path) -> None:
    folder = _clouds(tmp_path / "clouds")
    out = tmp_path / "esf.csv"
    rows = write_features_csv(folder, out, seed=3)
    assert [r.name for r in rows] == ["a_ball.ply", "b_box.ply"]
    lines = out.read_text(encoding="utf-8").splitlines()
    assert lines[0] == HEADER
    assert len(lines) == 3
    assert lines[1].startswith("a_ball.ply,") and lines[1].endswith(",")
    back = read_features_csv(out)
    assert [r.name for r in back] == [r.name for r in rows]
    for got, wrote in zip(back, rows, strict=True):
        assert got.features.shape == (640,)
        np.testing.assert_allclose(got.features, wrote.features, rtol=1e-8, atol=1e-12)


def test_rows_depend_on_seed_but_not_on_other_files(tmp_path: Path) -> None:
    folder = _clouds(tmp_path / "clouds")
    first = write_features_csv(folder, tmp_path / "1.csv", seed=0)
    again = write_features_csv(folder, tmp_path / "2.csv", seed=0)
    other = write_features_csv(folder, tmp_path / "3.csv", seed=1)
    np.testing.assert_array_equal(first[0].features, again[0].features)
    assert not np.array_equal(first[0].features, other[0].features)
    (folder / "a_ball.ply").unlink()
    alone = write_features_csv(folder, tmp_path / "4.csv", seed=0)
    np.testing.assert_array_equal(alone[0].features, first[1].features)


def test_reads_the_recorded_pcl_table(shared_data: Path) -> None:
    path = shared_data / "real_scans" / "pcl_esf_sample.csv"
    rows = read_features_csv(path)
    assert [r.name for r in rows] == [
        "gelatin_box.ply",
        "beans_tin.ply",
        "white_bread.ply",
        "popcorn.ply",
        "purple_block.ply",
        "donut.ply",
    ]
    assert rows[0].features[2] == pytest.approx(0.000169147)
    assert path.read_text(encoding="utf-8").splitlines()[0] == HEADER


def test_real_scans_folder_in_the_recorded_layout(shared_data: Path, tmp_path: Path) -> None:
    scans = tmp_path / "scans"
    scans.mkdir()
    for name in ("purple_block.ply", "white_bread.ply"):
        shutil.copy(shared_data / "real_scans" / name, scans / name)
    rows = write_features_csv(scans, tmp_path / "ours.csv")
    pcl = {
        r.name: r.features
        for r in read_features_csv(shared_data / "real_scans" / "pcl_esf_sample.csv")
    }
    for row in rows:
        cosine = (
            row.features
            @ pcl[row.name]
            / np.linalg.norm(row.features)
            / np.linalg.norm(pcl[row.name])
        )
        assert cosine > 0.95


def test_trailing_comma_is_optional(tmp_path: Path) -> None:
    values = ["0.5"] + ["0"] * 639
    path = _table(
        tmp_path, HEADER.rstrip(","), ",".join(["x.ply", *values]), "", _row_text("y.ply", values)
    )
    rows = read_features_csv(path)
    assert [r.name for r in rows] == ["x.ply", "y.ply"]
    assert rows[1].features[0] == 0.5


@pytest.mark.parametrize(
    ("lines", "message"),
    [
        ((), r"table\.csv:1: empty file"),
        (
            ("Object," + ",".join(FEATURE_COLUMNS),),
            r"table\.csv:1: column 1: expected header 'Name', got 'Object'",
        ),
        (
            (HEADER.replace("Feature17,", "Feature71,"),),
            r"table\.csv:1: column 18: expected header 'Feature17', got 'Feature71'",
        ),
        ((",".join(["Name", *FEATURE_COLUMNS[:600]]),), r"table\.csv:1: expected 641 header cells"),
        (
            (HEADER, _row_text("a.ply", ["0"] * 640), _row_text("b.ply", ["0"] * 639)),
            r"table\.csv:3: expected 641 cells \(Name and 640 features\), got 640",
        ),
        (
            (HEADER, _row_text("a.ply", ["0"] * 16 + ["zero"] + ["0"] * 623)),
            r"table\.csv:2: column 18 \(Feature17\): expected a finite number, got 'zero'",
        ),
        (
            (HEADER, _row_text("a.ply", ["nan"] + ["0"] * 639)),
            r"table\.csv:2: column 2 \(Feature1\): expected a finite number, got 'nan'",
        ),
        (
            (HEADER, _row_text(" ", ["0"] * 640)),
            r"table\.csv:2: column 1 \(Name\): empty cloud name",
        ),
        (
            (HEADER, _row_text("a.ply", ["0"] * 640), _row_text("a.ply", ["1"] * 640)),
            r"table\.csv:3: duplicate name 'a\.ply' \(first at line 2\)",
        ),
    ],
    ids=[
        "empty",
        "name",
        "feature17",
        "short-header",
        "short-row",
        "word",
        "nan",
        "no-name",
        "dup",
    ],
)
def test_malformed_tables(tmp_path: Path, lines: tuple[str, ...], message: str) -> None:
    with pytest.raises(FeatureTableError, match=message):
        read_features_csv(_table(tmp_path, *lines) if lines else _empty(tmp_path))


def _empty(tmp_path: Path) -> Path:
    path = tmp_path / "table.csv"
    path.write_text("", encoding="utf-8")
    return path


def test_folder_errors(tmp_path: Path) -> None:
    with pytest.raises(FeatureTableError, match=r"absent: not a folder"):
        write_features_csv(tmp_path / "absent", tmp_path / "o.csv")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FeatureTableError, match=r"empty: no \.ply files"):
        write_features_csv(tmp_path / "empty", tmp_path / "o.csv")
    (tmp_path / "empty" / "bad.ply").write_text("ply\nformat ascii 1.0\n")
    with pytest.raises(PlyFormatError, match=r"bad\.ply:1: .*end_header"):
        write_features_csv(tmp_path / "empty", tmp_path / "o.csv")


def test_write_rejects_bad_rows(tmp_path: Path) -> None:
    with pytest.raises(FeatureTableError, match=r"row 'x\.ply': expected 640 finite values"):
        write_feature_rows([FeatureRow("x.ply", np.zeros(639))], tmp_path / "o.csv")


def _full_disk(*args: object) -> int:
    raise OSError(errno.ENOSPC, "No space left on device")


def test_a_full_disk_leaves_the_previous_table_whole_and_no_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "esf.csv"
    rows = [FeatureRow("a.ply", np.linspace(0.0, 1.0, 640))]
    write_feature_rows(rows, out)
    before = out.read_bytes()
    monkeypatch.setattr(files_module.os, "write", _full_disk)
    with pytest.raises(FileAccessError, match=r"esf\.csv: the disk is full.*previous file is kept"):
        write_feature_rows([*rows, FeatureRow("b.ply", np.zeros(640))], out)
    assert out.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["esf.csv"]


def test_a_table_with_a_bad_byte_names_the_file_and_byte_offset(tmp_path: Path) -> None:
    path = tmp_path / "esf.csv"
    path.write_bytes(b"Name,Feature1\n\x81")
    with pytest.raises(
        FeatureTableError, match=r"^esf\.csv: not UTF-8 text: byte 0x81 at byte offset 14"
    ):
        read_features_csv(path)
