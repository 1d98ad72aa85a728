from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.scio import load_scio_scans
from toolsmith.worlds.spectral_models import PARAMETRIC_MODELS
from toolsmith.worlds.spectral_noise import (
    Clip,
    Gain,
    GaussianNoise,
    Offset,
    compose,
    default_corrupter,
)
from toolsmith.worlds.spectrometer import (
    WAVELENGTHS_NM,
    Spectrometer,
    SpectrumReading,
    stable_hash,
)

NAMES = [f"object_{i}" for i in range(12)]
HEADER = ["id", "Object Name", "Material", "outlier"] + [f"spectrum_{i} + 740" for i in range(331)]


def scio_file(path: Path, rows: list[list[str]]) -> Path:
    meta = ["name, test", "num_wavelengths, 331"]
    types = ["int", "unicode", "unicode", "str"] + ["float"] * 331
    lines = [*meta, ",".join(HEADER), ",".join(types), *(",".join(r) for r in rows)]
    path.write_text("\n".join(lines) + "\n")
    return path


def scan_row(name: str, material: str, level: float, outlier: str = "no") -> list[str]:
    return ["1", name, material, outlier] + [f"{level:.3f}"] * 331


def mean_spectrum(sensor: Spectrometer, material: str) -> np.ndarray:
    return np.mean([sensor.read(material, name).values for name in NAMES], axis=0)


def test_reading_validates_and_is_read_only() -> None:
    reading = SpectrumReading(WAVELENGTHS_NM, np.zeros(331))
    assert reading.values.dtype == np.float64 and not reading.values.flags.writeable
    with pytest.raises(ScenarioError, match="one shape"):
        SpectrumReading(WAVELENGTHS_NM, np.zeros(330))
    with pytest.raises(ScenarioError, match="non-finite"):
        SpectrumReading(WAVELENGTHS_NM, np.full(331, np.nan))
    with pytest.raises(ScenarioError, match="strictly increasing"):
        SpectrumReading(WAVELENGTHS_NM[::-1], np.zeros(331))


def test_stable_hash_is_pinned() -> None:
    assert stable_hash("object", 0, "foam", "yellow_foam") == stable_hash(
        "object", 0, "foam", "yellow_foam"
    )
    assert stable_hash("a", 1) == 0x8181C16B4AD83CC1  # the same in every process and release


def test_parametric_readings_are_deterministic_per_seed_and_name() -> None:
    first, second = Spectrometer(None, seed=3), Spectrometer(None, seed=3)
    a, b = first.read("wood", "plank"), second.read("wood", "plank")
    assert a.values.shape == (331,) and np.array_equal(a.wavelengths_nm, np.arange(740, 1071))
    assert np.array_equal(a.values, b.values)
    again = first.read("wood", "plank")
    assert not np.array_equal(a.values, again.values)  # a new reading has new noise
    second.read("metal", "other")  # other reads do not shift this object's sequence
    assert np.array_equal(again.values, second.read("wood", "plank").values)
    assert not np.array_equal(a.values, Spectrometer(None, seed=4).read("wood", "plank").values)


def test_same_object_same_clean_spectrum_different_objects_differ() -> None:
    sensor = Spectrometer(None, seed=0)
    rng = np.random.default_rng(0)
    one = sensor.clean_spectrum("paper", "box_a", rng)
    assert np.array_equal(one, Spectrometer(None, seed=0).clean_spectrum("paper", "box_a", rng))
    assert not np.allclose(one, sensor.clean_spectrum("paper", "box_b", rng))


def test_materials_are_far_apart_compared_with_the_noise() -> None:
    sensor = Spectrometer(None, seed=1)
    means = {m: mean_spectrum(sensor, m) for m in ("wood", "metal", "foam", "paper", "organic")}
    noise = 0.001
    for a in means:
        for b in means:
            if a < b:
                assert np.sqrt(np.mean((means[a] - means[b]) ** 2)) > 10 * noise, (a, b)


def test_paper_is_brighter_and_flatter_than_wood() -> None:
    sensor = Spectrometer(None, seed=1, corrupter=compose())
    wood, paper = mean_spectrum(sensor, "wood"), mean_spectrum(sensor, "paper")
    assert paper.mean() > wood.mean() + 0.1
    assert band_depth(paper, 975) < band_depth(wood, 975)
    assert abs(paper[-1] - paper[0]) < abs(wood[-1] - wood[0])


def band_depth(values: np.ndarray, centre_nm: float) -> float:
    at = lambda nm: float(values[int(nm) - 740])  # noqa: E731
    return 1.0 - at(centre_nm) / ((at(centre_nm - 35) + at(centre_nm + 35)) / 2.0)


def test_water_band_marks_wood_and_food_not_metal() -> None:
    sensor = Spectrometer(None, seed=2, corrupter=compose())
    assert band_depth(mean_spectrum(sensor, "wood"), 975) > 0.03
    assert band_depth(mean_spectrum(sensor, "organic"), 970) > 0.08
    assert abs(band_depth(mean_spectrum(sensor, "metal"), 975)) < 0.01


def test_unknown_material_lists_valid_ones() -> None:
    with pytest.raises(ScenarioError, match=r"unknown material 'glass' \(valid: ceramic, foam"):
        Spectrometer(None).read("glass", "x")


def test_missing_file_falls_back_with_a_warning(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.WARNING, logger="toolsmith.worlds.spectrometer"):
        sensor = Spectrometer(tmp_path / "missing.csv", seed=0)
    assert "missing.csv is absent" in caplog.text
    for material in PARAMETRIC_MODELS:
        assert sensor.source(material, "x") == f"model:{material}"
        values = sensor.read(material, "x").values
        assert values.shape == (331,) and np.all((values >= 0) & (values <= 1))


def test_corrupters_compose_in_order() -> None:
    rng = np.random.default_rng(0)
    clean = np.full(5, 0.5)
    assert np.allclose(compose(Offset(0.0), Gain(0.0), GaussianNoise(0.0))(clean, rng), clean)
    assert np.allclose(Clip(0.0, 0.4)(clean, rng), 0.4)
    shifted = Offset(0.1)(clean, np.random.default_rng(1))
    assert np.ptp(shifted) == pytest.approx(0.0) and not np.allclose(shifted, clean)
    noisy = default_corrupter()(np.full(2000, 0.5), np.random.default_rng(2))
    assert 0.0005 < np.std(np.diff(noisy)) / np.sqrt(2) < 0.002
    with pytest.raises(ScenarioError, match="GaussianNoise: sigma"):
        GaussianNoise(-1.0)


def test_scan_loader_on_a_small_file(tmp_path: Path) -> None:
    rows = [
        scan_row("cup", "Foam", 0.8),
        scan_row("cup", "foam", 0.7),
        scan_row("cup", "foam", 9.0, outlier="yes"),
        scan_row("mug", "ceramic", 0.5),
    ]
    library = load_scio_scans(scio_file(tmp_path / "scans.csv", rows))
    assert {m: len(v) for m, v in library.items()} == {"foam": 2, "ceramic": 1}
    assert library["foam"][0][0] == "cup" and library["foam"][0][1].shape == (331,)
    sensor = Spectrometer(tmp_path / "scans.csv", seed=0, corrupter=compose())
    assert sensor.source("foam", "anything") == "scan:cup"
    assert sensor.source("wood", "anything") == "model:wood"
    assert float(sensor.read("foam", "anything").values[0]) in (0.8, 0.7)


def test_scan_loader_errors_name_file_and_line(tmp_path: Path) -> None:
    bad = scan_row("cup", "foam", 0.8)
    bad[9] = "n/a"
    with pytest.raises(
        ScenarioError, match=r"bad\.csv:5: spectrum value 5 \(745 nm\): expected a number"
    ):
        load_scio_scans(scio_file(tmp_path / "bad.csv", [bad]))
    (tmp_path / "empty.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ScenarioError, match=r"empty\.csv: no header line with 'Object Name'"):
        load_scio_scans(tmp_path / "empty.csv")
    (tmp_path / "short.csv").write_text("Object Name,Material,spectrum_0 + 740\n")
    with pytest.raises(ScenarioError, match=r"short\.csv:1: expected 331 'spectrum_i \+ 740'"):
        load_scio_scans(tmp_path / "short.csv")
    with pytest.raises(ScenarioError, match=r"nothing\.csv: cannot read"):
        load_scio_scans(tmp_path / "nothing.csv")


def test_real_scans_load(shared_data: Path) -> None:
    library = load_scio_scans(shared_data / "scio" / "everyday_objects.csv")
    counts = {m: len(v) for m, v in library.items()}
    assert counts == {"foam": 140, "ceramic": 100, "plastic": 100, "skin": 20}
    assert len({name for name, _ in library["foam"]}) == 14
    values = np.array([v for _, v in library["plastic"]])
    assert values.shape == (100, 331) and values.min() > 0.0 and values.max() < 1.0


def test_real_backed_materials_look_like_one_real_object(shared_data: Path) -> None:
    path = shared_data / "scio" / "everyday_objects.csv"
    library = load_scio_scans(path)
    sensor = Spectrometer(path, seed=5)
    for material in ("foam", "plastic", "ceramic"):
        real_names = {name for name, _ in library[material]}
        sources = {sensor.source(material, name) for name in NAMES}
        assert all(s.startswith("scan:") and s[5:] in real_names for s in sources)
        assert len(sources) > 1  # catalogue objects spread over several real objects
        assert Spectrometer(path, seed=5).source(material, "yellow_foam") == sensor.source(
            material, "yellow_foam"
        )
    real = sensor.source("foam", "yellow_foam")[5:]
    scans = np.array([v for name, v in library["foam"] if name == real])
    reading = sensor.read("foam", "yellow_foam").values
    assert np.min(np.abs(scans - reading).mean(axis=1)) < 0.1 * scans.mean()
    assert sensor.source("wood", "plank") == "model:wood"


def test_real_data_materials_distinguishable_from_models(shared_data: Path) -> None:
    sensor = Spectrometer(shared_data / "scio" / "everyday_objects.csv", seed=0)
    wood, metal, foam = (mean_spectrum(sensor, m) for m in ("wood", "metal", "foam"))
    for a, b in ((wood, metal), (wood, foam), (metal, foam)):
        assert np.sqrt(np.mean((a - b) ** 2)) > 0.02
