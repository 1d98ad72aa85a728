from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from toolsmith.perception.errors import PerceptionError, PointCloudError
from toolsmith.perception.model_folder import DEFAULT_MODELS_DIR, has_models
from toolsmith.perception.shape.dataset import DatasetConfig, ShapeDataset, build_dataset
from toolsmith.perception.shape.features import canonical_points, esf_features, log_extents
from toolsmith.perception.shape.labels import OUTPUTS
from toolsmith.perception.shape.metrics import shape_metrics
from toolsmith.perception.shape.models import (
    EsfMlpModel,
    PointNetModel,
    load_default_shape_model,
    load_shape_model,
)
from toolsmith.perception.shape.networks import EsfMlpConfig, PointNetConfig, TrainSchedule
from toolsmith.perception.shape.training import train_esf_mlp, train_pointnet

# Sticks and vessels: the seen variants train, the held-out ones (round sticks, trays) test.
DATA = DatasetConfig(
    per_variant=5,
    views_per_shape=3,
    variants=("square_stick", "bowl", "round_stick", "tray"),
    max_points=400,
)
POINTNET = PointNetConfig(
    points=64, widths=(16, 32), head=(16,), predict_draws=2,
    schedule=TrainSchedule(epochs=60, batch_size=16, learning_rate=3e-3),
)  # fmt: skip
ESF = EsfMlpConfig(
    hidden=(32,),
    esf_samples=500,
    schedule=TrainSchedule(epochs=40, batch_size=16, learning_rate=3e-3),
)
HANDLE, SCOOP = OUTPUTS.index("handle"), OUTPUTS.index("scoop")


@pytest.fixture(scope="module")
def split() -> tuple[ShapeDataset, ShapeDataset]:
    data = build_dataset(DATA, seed=11)
    return data.subset(~data.held_out), data.subset(data.held_out)


@pytest.fixture(scope="module")
def pointnet(split: tuple[ShapeDataset, ShapeDataset]) -> PointNetModel:
    train, _ = split
    return train_pointnet(train.clouds(), train.labels, POINTNET, seed=0, data_version="test")


@pytest.fixture(scope="module")
def esf_mlp(split: tuple[ShapeDataset, ShapeDataset]) -> EsfMlpModel:
    train, _ = split
    features = esf_features(train.clouds(), ESF, seed=0)
    return train_esf_mlp(features, train.labels, ESF, seed=0, data_version="test")


def _rotation(seed: int) -> np.ndarray:
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def test_canonical_frame_ignores_the_input_frame() -> None:
    rng = np.random.default_rng(0)
    points = rng.normal(size=(300, 3)) * [0.1, 0.03, 0.01]
    points[:, 0] += 0.05 * points[:, 0] ** 2 / 0.01  # skewed along the long axis
    moved = points @ _rotation(1).T + [0.4, -0.2, 1.1]
    a, b = canonical_points(points), canonical_points(moved)
    assert np.allclose(a, b, atol=1e-9)
    assert np.var(a[:, 0]) > np.var(a[:, 1]) > np.var(a[:, 2])
    assert np.allclose(a.mean(axis=0), 0.0, atol=1e-12)
    sides = np.exp(log_extents(a))
    assert sides[0] > sides[1] > sides[2]


def test_bad_clouds_raise(pointnet: PointNetModel) -> None:
    with pytest.raises(PointCloudError, match=r"expected \(N, 3\) points"):
        canonical_points(np.zeros((10, 2)))
    with pytest.raises(PointCloudError, match="finite"):
        pointnet.predict(np.full((10, 3), np.nan))


@pytest.mark.parametrize("kind", ["pointnet", "esf_mlp"])
def test_a_fast_model_separates_unseen_sticks_from_unseen_trays(
    kind: str,
    split: tuple[ShapeDataset, ShapeDataset],
    request: pytest.FixtureRequest,
) -> None:
    model = request.getfixturevalue(kind)
    _, held = split
    probabilities = model.predict_batch(held.clouds())
    metrics = shape_metrics(probabilities, held.labels)
    outputs = metrics["outputs"]
    assert isinstance(outputs, dict)
    assert outputs["handle"]["auc"] > 0.8 and outputs["scoop"]["auc"] > 0.8
    trays = np.array([held.variant_names[v] == "tray" for v in held.variant])
    assert probabilities[trays, SCOOP].mean() > probabilities[~trays, SCOOP].mean() + 0.2
    assert probabilities[~trays, HANDLE].mean() > probabilities[trays, HANDLE].mean() + 0.2


@pytest.mark.parametrize("kind", ["pointnet", "esf_mlp"])
def test_save_load_gives_identical_predictions(
    kind: str,
    split: tuple[ShapeDataset, ShapeDataset],
    request: pytest.FixtureRequest,
    tmp_path: Path,
) -> None:
    model = request.getfixturevalue(kind)
    path = tmp_path / f"{kind}.pt"
    model.save(path)
    loaded = load_shape_model(path)
    assert type(loaded) is type(model) and loaded.kind == kind
    assert loaded.seed == 0 and loaded.data_version == "test"
    clouds = split[1].clouds()[:5]
    assert np.array_equal(loaded.predict_batch(clouds), model.predict_batch(clouds))
    scores = loaded.predict(clouds[0])
    assert list(scores) == list(OUTPUTS) and all(0.0 <= v <= 1.0 for v in scores.values())
    assert loaded.metadata()["config"] == model.metadata()["config"]


def test_predictions_do_not_depend_on_the_cloud_frame(pointnet: PointNetModel) -> None:
    cloud = np.random.default_rng(2).normal(size=(200, 3)) * [0.08, 0.02, 0.01]
    moved = cloud @ _rotation(3).T + [1.0, 2.0, 0.5]
    assert np.allclose(pointnet.predict_batch([cloud]), pointnet.predict_batch([moved]), atol=1e-5)


def test_training_is_reproducible_from_the_seed(split: tuple[ShapeDataset, ShapeDataset]) -> None:
    train, held = split
    config = PointNetConfig(
        points=32, widths=(8,), head=(8,), schedule=TrainSchedule(epochs=2, batch_size=16)
    )
    threads = torch.get_num_threads()
    a = train_pointnet(train.clouds(), train.labels, config, seed=5, data_version="x", threads=2)
    assert torch.get_num_threads() == threads
    b = train_pointnet(train.clouds(), train.labels, config, seed=5, data_version="x")
    c = train_pointnet(train.clouds(), train.labels, config, seed=6, data_version="x")
    clouds = held.clouds()[:4]
    assert np.array_equal(a.predict_batch(clouds), b.predict_batch(clouds))
    assert not np.array_equal(a.predict_batch(clouds), c.predict_batch(clouds))


def test_metrics_rank_and_threshold() -> None:
    labels = np.zeros((4, len(OUTPUTS)), dtype=np.float32)
    labels[:2, 0] = 1.0
    good = np.where(labels > 0.5, 0.9, 0.1)
    metrics = shape_metrics(good, labels)
    outputs = metrics["outputs"]
    assert isinstance(outputs, dict)
    assert outputs["hit"] == {
        "auc": 1.0,
        "accuracy": 1.0,
        "brier": pytest.approx(0.01),
        "positives": 2,
    }
    assert outputs["scoop"]["auc"] is None and metrics["mean_auc"] == 1.0
    reversed_ = shape_metrics(1.0 - good, labels)["outputs"]
    assert isinstance(reversed_, dict) and reversed_["hit"]["auc"] == 0.0
    with pytest.raises(PerceptionError, match="expected K > 0"):
        shape_metrics(good[:0], labels[:0])


def test_load_rejects_other_files(tmp_path: Path) -> None:
    (tmp_path / "junk.pt").write_bytes(b"junk")
    with pytest.raises(PerceptionError, match="not a shape model"):
        load_shape_model(tmp_path / "junk.pt")
    torch.save({"metadata_json": '{"format": "other", "kind": "x", "config": {}, "seed": 0, '
                '"data_version": ""}', "state_dict": {}}, tmp_path / "other.pt")  # fmt: skip
    with pytest.raises(PerceptionError, match="expected format toolsmith-shape-model/1"):
        load_shape_model(tmp_path / "other.pt")


def test_the_shipped_default_model_tells_bowls_from_sticks() -> None:
    if not has_models(DEFAULT_MODELS_DIR):
        with pytest.raises(PerceptionError, match="no default shape model"):
            load_default_shape_model()
        pytest.skip(f"{DEFAULT_MODELS_DIR} has no models (train them with the default config)")
    model = load_default_shape_model()
    config = DatasetConfig(per_variant=2, views_per_shape=2, variants=("bowl", "square_stick"))
    data = build_dataset(config, seed=99)
    scores = model.predict_batch(data.clouds())
    bowls = np.array([data.variant_names[v] == "bowl" for v in data.variant])
    assert scores[bowls, SCOOP].min() > scores[~bowls, SCOOP].max()
    assert scores[~bowls, HANDLE].min() > scores[bowls, HANDLE].max()
