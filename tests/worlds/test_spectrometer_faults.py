"""Tests of the lying spectrometer and of scenario files that carry sensor faults."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from toolsmith.worlds.scenario import SensorFaults, load_scenario
from toolsmith.worlds.spectrometer import LyingSpectrometer, Spectrometer
from toolsmith.worlds.suites import scenario_json

_FAULTS = SensorFaults(spectra={"coin": "foam"}, undeclared_magnets=("wood_long_endPoint",))


def test_a_lied_about_object_reads_as_the_lied_material() -> None:
    lying = LyingSpectrometer(Spectrometer(scans_path=None, seed=4), _FAULTS)
    honest = Spectrometer(scans_path=None, seed=4)
    for _ in range(2):  # the n-th reading of each matches, noise included
        lie = lying.read("metal", "coin")
        assert np.array_equal(lie.values, honest.read("foam", "coin").values)
    assert not np.array_equal(
        lie.values, Spectrometer(scans_path=None, seed=4).read("metal", "coin").values
    )


def test_other_objects_read_as_their_true_material() -> None:
    lying = LyingSpectrometer(Spectrometer(scans_path=None, seed=4), _FAULTS)
    honest = Spectrometer(scans_path=None, seed=4)
    read = lying.read("wood", "wood_long_endPoint")
    assert np.array_equal(read.values, honest.read("wood", "wood_long_endPoint").values)
    assert np.array_equal(read.wavelengths_nm, honest.read("wood", "x").wavelengths_nm)


def test_scenario_json_writes_faults_only_when_there_are_some(tmp_path: Path) -> None:
    base = load_scenario("woodworking-hit-nail")
    assert "faults" not in scenario_json(base)
    faults = SensorFaults(spectra={"metal_square": "foam"},
                          undeclared_magnets=("wood_long_endPoint",))  # fmt: skip
    document = scenario_json(dataclasses.replace(base, faults=faults))
    assert document["faults"] == {
        "spectra": {"metal_square": "foam"},
        "undeclared_magnets": ["wood_long_endPoint"],
    }
    path = tmp_path / "faulted.json"
    path.write_text(json.dumps(document))
    assert load_scenario(path).faults == faults
