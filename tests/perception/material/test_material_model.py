"""Tests of the material classifier (material_model, _network, _training): train, predict, load."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from toolsmith.perception.errors import SpectrumError
from toolsmith.perception.material.data import MATERIAL_CLASSES
from toolsmith.perception.material.model import MaterialModel, MaterialPrediction
from toolsmith.perception.material.network import FAST_CONFIG, MaterialModelConfig
from toolsmith.perception.material.spectra import ScioTable, read_scio_csv
from toolsmith.perception.material.training import train_material_model
from toolsmith.worlds.spectrometer import WAVELENGTHS_NM, Spectrometer, SpectrumReading

SIM_ONLY = replace(FAST_CONFIG, data=replace(FAST_CONFIG.data, real_scans_path=None))


@pytest.fixture(scope="module")
def sim_model() -> MaterialModel:
    """A fast model trained on simulated spectra only (all six parametric models)."""
    model, metrics = train_material_model(SIM_ONLY, seed=0)
    assert metrics.data_version == "sim-only+sim-v1"
    return model


@pytest.fixture(scope="module")
def everyday(shared_data: Path) -> ScioTable:
    """The real everyday-object scans."""
    return read_scio_csv(shared_data / "scio" / "everyday_objects.csv")


def _unseen_readings(material: str, count: int = 20) -> np.ndarray:
    """Return one reading each of ``count`` simulated objects never trained on."""
    spectrometer = Spectrometer(scans_path=None, seed=1234)
    return np.stack([spectrometer.read(material, f"unseen_{i}").values for i in range(count)])


def test_fast_model_separates_wood_metal_and_paper_on_unseen_objects(
    sim_model: MaterialModel,
) -> None:
    for material in ("wood", "metal", "paper"):
        probabilities, p_pierce = sim_model.predict_batch(_unseen_readings(material))
        predicted = [MATERIAL_CLASSES[i] for i in probabilities.argmax(axis=1)]
        assert predicted.count(material) >= 16, (material, predicted)
        assert np.median(p_pierce) > 0.5 if material == "paper" else np.median(p_pierce) < 0.5


def test_prediction_is_a_valid_distribution_with_the_best_class(sim_model: MaterialModel) -> None:
    prediction = sim_model.predict(_unseen_readings("metal", 1)[0])
    assert tuple(prediction.probabilities) == MATERIAL_CLASSES
    assert sum(prediction.probabilities.values()) == pytest.approx(1.0)
    assert prediction.material == max(MATERIAL_CLASSES, key=prediction.probabilities.__getitem__)
    assert prediction.confidence == prediction.probabilities[prediction.material]
    assert prediction.pierceable == (prediction.p_pierceable >= 0.5)


def test_predict_rejects_wrong_shapes_and_foreign_wavelengths(sim_model: MaterialModel) -> None:
    with pytest.raises(SpectrumError, match=r"expected a spectrum of shape \(331,\), got \(330,\)"):
        sim_model.predict(np.ones(330))
    with pytest.raises(SpectrumError, match="values must be finite"):
        sim_model.predict(np.full(331, np.inf))
    shifted = SpectrumReading(WAVELENGTHS_NM + 0.5, np.full(331, 0.5))
    with pytest.raises(SpectrumError, match="wavelengths are not 740-1070 nm"):
        sim_model.predict_reading(shifted)
    reading = Spectrometer(scans_path=None, seed=2).read("wood", "stick")
    assert sim_model.predict_reading(reading) == sim_model.predict(reading.values)


def test_material_prediction_checks_its_fields() -> None:
    uniform = dict.fromkeys(MATERIAL_CLASSES, 1.0 / 6.0)
    with pytest.raises(SpectrumError, match="expected classes plastic, wood"):
        MaterialPrediction({"wood": 1.0}, "wood", 1.0, 0.0)
    with pytest.raises(SpectrumError, match="lie in \\[0, 1\\] and sum to 1"):
        MaterialPrediction({**uniform, "wood": 0.5}, "wood", 0.5, 0.0)
    skewed = dict(zip(MATERIAL_CLASSES, (0.1, 0.5, 0.2, 0.1, 0.05, 0.05), strict=True))
    with pytest.raises(SpectrumError, match=r"'metal' with confidence .* is not the most probable"):
        MaterialPrediction(skewed, "metal", skewed["metal"], 0.2)


def test_training_is_reproducible_from_the_seed() -> None:
    first, metrics = train_material_model(SIM_ONLY, seed=7)
    again, _ = train_material_model(SIM_ONLY, seed=7)
    other, _ = train_material_model(SIM_ONLY, seed=8)
    spectra = _unseen_readings("foam", 5)
    np.testing.assert_array_equal(first.predict_batch(spectra)[0], again.predict_batch(spectra)[0])
    assert not np.allclose(first.predict_batch(spectra)[0], other.predict_batch(spectra)[0])
    assert metrics.seconds < 5.0
    json.dumps(metrics.to_json())


def test_training_leaves_torch_global_state_alone() -> None:
    torch.manual_seed(99)
    expected = torch.rand(3)
    threads = torch.get_num_threads()
    torch.manual_seed(99)
    train_material_model(replace(SIM_ONLY, epochs=1), seed=1)
    np.testing.assert_array_equal(torch.rand(3).numpy(), expected.numpy())
    assert torch.get_num_threads() == threads


def test_save_load_round_trip_gives_identical_predictions(
    sim_model: MaterialModel, tmp_path: Path
) -> None:
    path = tmp_path / "material.pt"
    sim_model.save(path)
    loaded = MaterialModel.load(path)
    spectra = np.concatenate([_unseen_readings(m, 4) for m in MATERIAL_CLASSES])
    for got, want in zip(
        loaded.predict_batch(spectra), sim_model.predict_batch(spectra), strict=True
    ):
        np.testing.assert_array_equal(got, want)
    assert loaded.config == sim_model.config and loaded.seed == 0
    assert loaded.metadata() == sim_model.metadata()
    assert path.stat().st_size < 200_000


def test_load_rejects_missing_foreign_and_tampered_files(
    sim_model: MaterialModel, tmp_path: Path
) -> None:
    with pytest.raises(SpectrumError, match=r"none\.pt: cannot read"):
        MaterialModel.load(tmp_path / "none.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a torch file")
    with pytest.raises(SpectrumError, match=r"junk\.pt: not a material model file"):
        MaterialModel.load(tmp_path / "junk.pt")
    path = tmp_path / "old.pt"
    sim_model.save(path)
    payload = torch.load(path, weights_only=True)
    metadata = json.loads(payload["metadata_json"])
    torch.save({**payload, "metadata_json": json.dumps({**metadata, "format": "v0"})}, path)
    with pytest.raises(SpectrumError, match=r"old\.pt: metadata: expected format .*, got 'v0'"):
        MaterialModel.load(path)
    wider = {**metadata, "config": {**metadata["config"], "hidden": [64]}}
    torch.save({**payload, "metadata_json": json.dumps(wider)}, path)
    with pytest.raises(SpectrumError, match=r"old\.pt: weights do not fit the stored config"):
        MaterialModel.load(path)


def test_config_rejects_impossible_settings() -> None:
    with pytest.raises(SpectrumError, match="hidden widths >= 1"):
        MaterialModelConfig(hidden=())
    with pytest.raises(SpectrumError, match="dropout in \\[0, 1\\)"):
        MaterialModelConfig(dropout=1.0)


def test_real_foam_scans_get_high_p_pierceable(everyday: ScioTable) -> None:
    model, metrics = train_material_model(FAST_CONFIG, seed=0, real=everyday)
    assert metrics.data_version.startswith("everyday_objects.csv:")
    _, p_pierce = model.predict_batch(everyday.values)
    by_material = {
        m: p_pierce[[i for i, x in enumerate(everyday.materials) if x == m]]
        for m in ("foam", "plastic", "ceramic")
    }
    assert np.mean(by_material["foam"] > 0.5) > 0.8
    assert np.mean(by_material["plastic"] > 0.5) < 0.2
    assert np.mean(by_material["ceramic"] > 0.5) < 0.2
