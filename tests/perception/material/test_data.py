"""Tests of perception.material.data: the real-plus-simulated training set."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from toolsmith.perception.errors import SpectrumError
from toolsmith.perception.material.data import (
    MATERIAL_CLASSES,
    PIERCEABLE_CLASSES,
    TrainingDataConfig,
    build_training_set,
    data_version,
)
from toolsmith.perception.material.spectra import ScioTable, read_scio_csv

SMALL = TrainingDataConfig(real_augment=2, sim_objects_per_material=3, sim_readings_per_object=2)


@pytest.fixture(scope="module")
def everyday(shared_data: Path) -> ScioTable:
    """The real everyday-object scans."""
    return read_scio_csv(shared_data / "scio" / "everyday_objects.csv")


def test_pierceable_classes_are_foam_and_paper() -> None:
    assert {"foam", "paper"} == PIERCEABLE_CLASSES
    assert MATERIAL_CLASSES == ("plastic", "wood", "metal", "foam", "paper", "ceramic")


def test_simulated_only_set_covers_all_six_classes_with_catalogue_objects() -> None:
    data = build_training_set(SMALL, seed=0, real=None)
    counts = data.class_counts()
    assert set(counts) == set(MATERIAL_CLASSES) and min(counts.values()) >= 3 * 2
    assert counts["wood"] == 12 * 2 and counts["metal"] == 11 * 2  # the catalogue's objects
    assert counts["paper"] == 4 * 2 and counts["ceramic"] == 3 * 2  # 2 catalogue + 1 synthetic
    assert "sim_ceramic_000" in data.objects and set(data.origins) == {"model"}
    again = build_training_set(SMALL, seed=0, real=None)
    np.testing.assert_array_equal(data.values, again.values)
    assert not np.allclose(build_training_set(SMALL, seed=1, real=None).values, data.values)


def test_real_set_keeps_real_classes_drops_skin_and_simulates_the_rest(everyday: ScioTable) -> None:
    data = build_training_set(SMALL, seed=0, real=everyday, exclude_objects=frozenset({"ball"}))
    counts = data.class_counts()
    assert counts["foam"] == (140 - 10) * 3 and counts["plastic"] == 100 * 3
    assert counts["ceramic"] == 100 * 3 and counts["wood"] == 12 * 2
    assert "ball" not in data.objects and "hand" not in data.objects
    real_rows = [i for i, origin in enumerate(data.origins) if origin == "real"]
    noisy_rows = [i for i, origin in enumerate(data.origins) if origin == "real+noise"]
    assert len(real_rows) == 330 and len(noisy_rows) == 660
    assert not np.allclose(data.values[real_rows[0]], data.values[real_rows[0] + 1])
    model_rows = [i for i, origin in enumerate(data.origins) if origin == "model"]
    assert {MATERIAL_CLASSES[data.labels[i]] for i in model_rows} == {"wood", "metal", "paper"}


def test_data_version_names_file_content_and_held_out_objects(everyday: ScioTable) -> None:
    version = data_version(everyday, frozenset({"ball", "pie"}))
    assert version.startswith("everyday_objects.csv:") and version.endswith("-ball,pie+sim-v1")
    assert data_version(None, frozenset()) == "sim-only+sim-v1"


def test_training_data_config_rejects_empty_simulation() -> None:
    with pytest.raises(SpectrumError, match="at least one simulated object and reading"):
        TrainingDataConfig(sim_readings_per_object=0)


def test_real_scans_off_the_scio_grid_are_rejected() -> None:
    table = ScioTable("odd.csv", np.arange(3.0), ("cup",), ("foam",), np.ones((1, 3)), (12,))
    with pytest.raises(SpectrumError, match=r"odd\.csv: expected the SCiO grid 740-1070 nm"):
        build_training_set(SMALL, seed=0, real=table)
