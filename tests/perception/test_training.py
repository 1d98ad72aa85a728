from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pytest

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.model_folder import MANIFEST_FORMAT
from toolsmith.perception.shape.dataset import DATA_VERSION
from toolsmith.perception.shape.models import KINDS, load_shape_model
from toolsmith.perception.training import (
    CONFIGS,
    EXTRA_TRAINERS,
    SHAPE_MODEL_FILE,
    TrainingReport,
    get_config,
    train_perception,
)


@pytest.fixture(scope="module")
def fast(tmp_path_factory: pytest.TempPathFactory) -> TrainingReport:
    return train_perception(tmp_path_factory.mktemp("models"), "fast", seed=3)


def test_fast_training_writes_models_and_a_manifest(fast: TrainingReport) -> None:
    out = fast.out_dir
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest == json.loads(json.dumps(fast.manifest.to_json()))
    assert manifest["format"] == MANIFEST_FORMAT and manifest["seed"] == 3
    assert manifest["config_name"] == "fast" and manifest["config"]["name"] == "fast"
    assert manifest["data_version"].startswith(DATA_VERSION + ":")
    assert len(manifest["data_fingerprint"]) == 64
    dataset = manifest["dataset"]
    assert dataset["train_clouds"] + dataset["held_out_clouds"] == dataset["clouds"] > 0
    assert set(dataset["held_out_variants"]) == {"tray", "round_stick"}
    assert set(manifest["seconds"]) >= {"data", "esf_features", "esf_mlp", "pointnet", "total"}


def test_the_better_kind_on_held_out_shapes_is_chosen(fast: TrainingReport) -> None:
    shape = fast.manifest.to_json()["shape"]
    assert isinstance(shape, dict)
    kinds = shape["kinds"]
    assert set(kinds) == set(KINDS) and shape["chosen"] == fast.chosen
    aucs = {k: v["metrics"]["held_out"]["mean_auc"] for k, v in kinds.items()}
    assert aucs[fast.chosen] == max(aucs.values())
    for entry in kinds.values():
        held = entry["metrics"]["held_out"]
        assert set(held["outputs"]) >= {"handle", "scoop"} and 0.0 <= held["mean_accuracy"] <= 1.0
        assert (fast.out_dir / entry["file"]).exists()
    chosen = load_shape_model(fast.out_dir / SHAPE_MODEL_FILE)
    assert chosen.kind == fast.chosen
    cloud = np.random.default_rng(0).normal(size=(100, 3)) * 0.03
    same = fast.models[fast.chosen].predict_batch([cloud])
    assert np.array_equal(chosen.predict_batch([cloud]), same)


def test_the_material_model_is_trained_into_the_same_manifest(fast: TrainingReport) -> None:
    assert "material" in EXTRA_TRAINERS
    extra = fast.manifest.to_json()["extra"]
    assert isinstance(extra, dict)
    material = extra["material"]
    assert (fast.out_dir / material["file"]).exists() and "metrics" in material


def test_extra_trainers_are_a_plug_point(tmp_path: Path) -> None:
    calls: list[tuple[Path, str, int]] = []

    def counting(out_dir: Path, config_name: str, seed: int) -> Mapping[str, object]:
        calls.append((out_dir, config_name, seed))
        (out_dir / "counter.txt").write_text("1")
        return {"file": "counter.txt", "metrics": {"ok": True}}

    config = CONFIGS["fast"]
    report = train_perception(tmp_path, config, seed=1, extra_trainers={"counter": counting})
    assert calls == [(tmp_path, "fast", 1)]
    written = report.manifest.to_json()
    assert written["extra"] == {"counter": {"file": "counter.txt", "metrics": {"ok": True}}}
    seconds = written["seconds"]
    assert isinstance(seconds, dict) and "counter" in seconds and "material" not in seconds


def test_unknown_config_names_the_valid_ones(tmp_path: Path) -> None:
    with pytest.raises(
        PerceptionError, match=r"unknown training config 'huge' \(valid: default, fast\)"
    ):
        train_perception(tmp_path, "huge")
    assert get_config("default").dataset.per_variant > get_config("fast").dataset.per_variant
