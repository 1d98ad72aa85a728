"""Tests of perception.material.spectra: the SCiO reader (both layouts) and the derivatives."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from toolsmith.perception.errors import PerceptionError, SpectrumError
from toolsmith.perception.material.spectra import (
    Preprocessing,
    ScioTable,
    first_derivative,
    read_scio_csv,
    spectrum_features,
)
from toolsmith.worlds.scio import load_scio_scans

GRID = np.arange(740.0, 1071.0, 1.0)


def _quadratic(wavelengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return a quadratic spectrum and its exact derivative."""
    x = wavelengths - 905.0
    return 0.5 + 2e-4 * x + 1e-6 * x**2, 2e-4 + 2e-6 * x


def _write_export(
    path: Path,
    rows: list[list[str]],
    name_column: str = "Object Name",
    material: bool = True,
    wavelengths: int = 4,
) -> Path:
    """Write a small SCiO-style export: 2 metadata lines, header, types, then ``rows``."""
    header = ["id", name_column] + (["Material"] if material else []) + ["outlier"]
    header += [f"spectrum_{i} + 740" for i in range(wavelengths)] + ["wr_raw_0"]
    types = ["int", "unicode"] + (["unicode"] if material else []) + ["str"]
    types += ["float"] * (wavelengths + 1)
    lines = ["name, test", "num_wavelengths, 4", ",".join(header), ",".join(types)]
    lines += [",".join(row) for row in rows]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_savgol_and_gradient_derivatives_are_exact_on_a_quadratic() -> None:
    values, expected = _quadratic(GRID)
    for method in ("savgol", "gradient"):
        derivative = first_derivative(values, GRID, Preprocessing(derivative=method))
        assert derivative.shape == (1, GRID.size)
        np.testing.assert_allclose(derivative[0], expected, rtol=0, atol=1e-12)


def test_gradient_follows_a_sine_on_a_coarse_uneven_grid() -> None:
    grid = np.cumsum(np.r_[740.0, np.tile([1.0, 2.0], 110)])
    values = 0.5 + 0.1 * np.sin(grid / 20.0)
    derivative = first_derivative(values, grid, Preprocessing(derivative="gradient"))
    np.testing.assert_allclose(derivative[0], 0.1 / 20.0 * np.cos(grid / 20.0), atol=2e-5)


def test_savgol_smooths_white_noise_in_the_derivative() -> None:
    rng = np.random.default_rng(0)
    values, expected = _quadratic(GRID)
    noisy = values + rng.normal(0.0, 1e-3, size=(50, GRID.size))
    raw = np.diff(noisy, axis=1) - expected[:-1]
    smoothed = first_derivative(noisy, GRID, Preprocessing(window=21))[:, 10:-10] - expected[10:-10]
    assert smoothed.std() < raw.std() / 10.0


def test_derivative_ignores_an_offset_and_mean_normalisation_a_gain() -> None:
    values, expected = _quadratic(GRID)
    config = Preprocessing(derivative="gradient", normalisation="mean")
    shifted = first_derivative(np.stack([values, values + 0.05]), GRID, config)
    np.testing.assert_allclose(shifted[0], shifted[1], atol=1e-15)
    features = spectrum_features(np.stack([values, 1.7 * values]), GRID, config)
    np.testing.assert_allclose(features[0], features[1], atol=1e-15)
    np.testing.assert_allclose(features[0], expected / values.mean(), atol=1e-12)


def test_l2_normalisation_gives_unit_rows_and_none_keeps_the_derivative() -> None:
    values, expected = _quadratic(GRID)
    unit = spectrum_features(values, GRID, Preprocessing(normalisation="l2"))
    assert np.linalg.norm(unit[0]) == pytest.approx(1.0)
    raw = spectrum_features(
        values, GRID, Preprocessing(derivative="gradient", normalisation="none")
    )
    np.testing.assert_allclose(raw[0], expected, atol=1e-12)


def test_features_reject_bad_shapes_values_and_grids() -> None:
    config = Preprocessing()
    with pytest.raises(
        SpectrumError, match=r"expected values of shape \(K,\) or \(N, K\) with K = 331"
    ):
        spectrum_features(np.ones(330), GRID, config)
    with pytest.raises(SpectrumError, match="values must be finite"):
        spectrum_features(np.r_[np.ones(330), np.nan], GRID, config)
    uneven = np.r_[GRID[:-1], 1075.0]
    with pytest.raises(SpectrumError, match="savgol needs an even grid of at least 11"):
        first_derivative(np.ones(331), uneven, config)
    with pytest.raises(SpectrumError, match="strictly increasing"):
        first_derivative(np.ones(331), GRID[::-1], config)


def test_preprocessing_validates_and_round_trips_through_json() -> None:
    with pytest.raises(
        SpectrumError, match=r"unknown derivative 'fft' \(valid: savgol, gradient\)"
    ):
        Preprocessing(derivative="fft")
    with pytest.raises(SpectrumError, match="unknown normalisation 'snv'"):
        Preprocessing(normalisation="snv")
    with pytest.raises(SpectrumError, match="odd window > polyorder >= 1, got window 10"):
        Preprocessing(window=10)
    config = Preprocessing(window=15, polyorder=3, normalisation="l2")
    assert Preprocessing.from_json(config.to_json()) == config
    with pytest.raises(SpectrumError, match="missing field 'window'"):
        Preprocessing.from_json({"derivative": "savgol", "normalisation": "mean", "polyorder": 2})
    assert issubclass(SpectrumError, PerceptionError)


def test_reader_reads_both_layouts_and_skips_types_blanks_and_outliers(tmp_path: Path) -> None:
    rows = [
        ["1", "cup", "Foam", "no", "0.1", "0.2", "0.3", "0.4", "9"],
        ["2", "cup", "foam", "yes", "9", "9", "9", "9", "9"],
        [],
        ["3", "mug", "ceramic", "no", "0.5", "0.5", "0.6", "0.6", "9"],
    ]
    table = read_scio_csv(_write_export(tmp_path / "everyday.csv", rows))
    assert table.object_names == ("cup", "mug")
    assert table.materials == ("foam", "ceramic")
    assert table.lines == (5, 8)
    np.testing.assert_array_equal(table.wavelengths_nm, [740.0, 741.0, 742.0, 743.0])
    np.testing.assert_array_equal(table.scans_of("mug"), [[0.5, 0.5, 0.6, 0.6]])
    sample = [["7", "donut", "no", "0.3", "0.3", "0.3", "0.3", "1"]]
    other = read_scio_csv(_write_export(tmp_path / "s.csv", sample, "Object", material=False))
    assert other.object_names == ("donut",) and other.materials == (None,)
    with pytest.raises(SpectrumError, match=r"s.csv: no scans of 'cup' \(objects: donut\)"):
        other.scans_of("cup")


@pytest.mark.parametrize(
    ("row", "message"),
    [
        (["1", "cup", "foam", "no", "0.1", "abc", "0.3", "0.4"],
         r"bad.csv:5:6: column 'spectrum_1 \+ 740': expected a finite number, got 'abc'"),
        (["1", "cup", "foam", "no", "0.1", "0.2", "nan", "0.4"],
         r"bad.csv:5:7: column 'spectrum_2 \+ 740': expected a finite number, got 'nan'"),
        (["1", "cup", "foam", "no", "0.1"], r"bad.csv:5: expected at least 8 columns, got 5"),
        (["1", " ", "foam", "no", "0.1", "0.2", "0.3", "0.4"],
         r"bad.csv:5:2: column 'Object Name': empty"),
        (["1", "cup", "", "no", "0.1", "0.2", "0.3", "0.4"],
         r"bad.csv:5:3: column 'Material': empty"),
    ],
)  # fmt: skip
def test_reader_names_file_line_and_column_of_a_bad_cell(
    tmp_path: Path, row: list[str], message: str
) -> None:
    with pytest.raises(SpectrumError, match=message):
        read_scio_csv(_write_export(tmp_path / "bad.csv", [row]))


def test_reader_rejects_missing_files_headers_columns_and_scans(tmp_path: Path) -> None:
    with pytest.raises(SpectrumError, match=r"absent\.csv: cannot read: No such file"):
        read_scio_csv(tmp_path / "absent.csv")
    (tmp_path / "nohead.csv").write_text("a,b\n1,2\n", encoding="utf-8")
    with pytest.raises(SpectrumError, match=r"nohead.csv: no header line with an object-name"):
        read_scio_csv(tmp_path / "nohead.csv")
    (tmp_path / "nospec.csv").write_text("x\nObject,foo\ncup,1\n", encoding="utf-8")
    with pytest.raises(SpectrumError, match=r"nospec.csv:2: expected 'spectrum_<i> \+ <start nm>'"):
        read_scio_csv(tmp_path / "nospec.csv")
    (tmp_path / "order.csv").write_text(
        "Object,spectrum_1 + 740,spectrum_0 + 740\ncup,1,2\n", encoding="utf-8"
    )
    with pytest.raises(
        SpectrumError, match=r"order.csv:1:3: 'spectrum_0 \+ 740': wavelengths must"
    ):
        read_scio_csv(tmp_path / "order.csv")
    with pytest.raises(SpectrumError, match=r"empty\.csv: no scans after the header on line 3"):
        read_scio_csv(_write_export(tmp_path / "empty.csv", []))


def test_reader_agrees_with_the_world_loader_on_the_everyday_objects(shared_data: Path) -> None:
    path = shared_data / "scio" / "everyday_objects.csv"
    table = read_scio_csv(path)
    assert len(table) == 360 and len(table.objects()) == 36
    np.testing.assert_array_equal(table.wavelengths_nm, GRID)
    counts = {m: table.materials.count(m) for m in set(table.materials)}
    assert counts == {"foam": 140, "ceramic": 100, "plastic": 100, "skin": 20}
    assert table.lines[0] == 12
    for material, scans in load_scio_scans(path).items():
        rows = [i for i, m in enumerate(table.materials) if m == material]
        assert [table.object_names[i] for i in rows] == [name for name, _ in scans]
        np.testing.assert_array_equal(table.values[rows], np.stack([v for _, v in scans]))


def test_reader_reads_the_real_scans_sample_without_materials(shared_data: Path) -> None:
    table = read_scio_csv(shared_data / "real_scans" / "scio_sample.csv")
    assert set(table.objects()) == {
        "white_bread", "donut", "beans_tin", "gelatin_box", "popcorn", "purple_block",
    }  # fmt: skip
    assert table.materials == (None,) * len(table) and table.values.shape == (6, 331)
    assert np.all((table.values > 0.0) & (table.values < 1.0))


def test_table_rejects_values_that_do_not_match_names_and_wavelengths() -> None:
    with pytest.raises(
        SpectrumError, match=r"t.csv: expected values of shape \(2, 3\), got \(1, 3\)"
    ):
        ScioTable("t.csv", np.arange(3.0), ("a", "b"), (None, None), np.ones((1, 3)), (1, 2))
    with pytest.raises(SpectrumError, match="one name, material and line per scan of 1"):
        ScioTable("t.csv", np.arange(3.0), ("a",), (None, None), np.ones((1, 3)), (1,))


def test_a_scio_export_with_a_bad_byte_names_the_file_and_byte_offset(tmp_path: Path) -> None:
    path = tmp_path / "scans.csv"
    path.write_bytes(b"Object,Material\ncup\xe9,plastic\n")
    with pytest.raises(
        SpectrumError, match=r"^scans\.csv: not UTF-8 text: byte 0xe9 at byte offset 19"
    ):
        read_scio_csv(path)
