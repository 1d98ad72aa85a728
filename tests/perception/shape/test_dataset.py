from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.shape.dataset import (
    DATA_VERSION,
    DatasetConfig,
    ShapeDataset,
    ShapeRenderer,
    build_dataset,
)
from toolsmith.perception.shape.generator import generate_shape
from toolsmith.perception.shape.labels import OUTPUTS

TINY = DatasetConfig(per_variant=2, views_per_shape=2, variants=("square_plate", "tray"))


@pytest.fixture(scope="module")
def tiny() -> ShapeDataset:
    return build_dataset(TINY, seed=3)


def test_tiny_dataset_has_consistent_arrays(tiny: ShapeDataset) -> None:
    assert len(tiny) == 8
    assert tiny.points.dtype == np.float32 and tiny.points.shape[1] == 3
    assert tiny.offsets.dtype == np.int64 and tiny.offsets[-1] == len(tiny.points)
    assert np.all(np.diff(tiny.offsets) >= TINY.min_points)
    assert np.all(np.diff(tiny.offsets) <= TINY.max_points)
    assert tiny.labels.shape == (8, len(OUTPUTS)) and tiny.labels.dtype == np.float32
    assert tiny.variant_names == ("square_plate", "tray")
    assert tiny.held_out.tolist() == [False] * 4 + [True] * 4
    assert tiny.data_version == DATA_VERSION and tiny.seed == 3
    for k in range(len(tiny)):
        assert np.allclose(tiny.cloud(k).mean(axis=0), 0.0, atol=1e-5)


def test_labels_are_the_generator_labels(tiny: ShapeDataset) -> None:
    for k in range(len(tiny)):
        name = tiny.variant_names[tiny.variant[k]]
        draw = int(tiny.shape_index[k]) % TINY.per_variant
        expected = generate_shape(name, draw, seed=3).label_vector()
        assert np.array_equal(tiny.labels[k], expected)


def test_clouds_look_like_the_part(tiny: ShapeDataset) -> None:
    for k in range(len(tiny)):
        cloud = tiny.cloud(k)
        shape = generate_shape(tiny.variant_names[tiny.variant[k]], int(tiny.shape_index[k]) % 2, 3)
        size = float(np.linalg.norm(shape.spec.dimensions_m))
        extent = float(np.linalg.norm(np.ptp(cloud, axis=0)))
        # A partial view spans a good share of the part and never much more than the part.
        assert 0.3 * size < extent < size + 0.02
    plate = tiny.cloud(0)
    assert np.ptp(plate[:, 2]) < 0.015 < np.ptp(plate[:, 0])


def test_same_seed_same_data_other_seed_differs(tiny: ShapeDataset) -> None:
    assert build_dataset(TINY, seed=3).fingerprint() == tiny.fingerprint()
    assert build_dataset(TINY, seed=4).fingerprint() != tiny.fingerprint()


def test_worker_processes_give_the_same_data(tiny: ShapeDataset) -> None:
    config = replace(TINY, workers=2)
    assert build_dataset(config, seed=3).fingerprint() == tiny.fingerprint()


def test_save_load_and_subset(tiny: ShapeDataset, tmp_path: Path) -> None:
    path = tmp_path / "data.npz"
    tiny.save(path)
    loaded = ShapeDataset.load(path)
    assert loaded.fingerprint() == tiny.fingerprint()
    assert loaded.variant_names == tiny.variant_names and loaded.seed == 3
    assert loaded.config_json == tiny.config_json
    held = tiny.subset(tiny.held_out)
    assert len(held) == 4 and held.held_out.all()
    assert np.array_equal(held.cloud(0), tiny.cloud(4))
    (tmp_path / "bad.npz").write_bytes(b"not a dataset")
    with pytest.raises(PerceptionError, match="cannot read a shape dataset"):
        ShapeDataset.load(tmp_path / "bad.npz")


def test_progress_reports_every_shape() -> None:
    calls: list[tuple[str, int, int]] = []
    config = DatasetConfig(per_variant=3, views_per_shape=1, variants=("coin",))
    build_dataset(config, seed=0, progress=lambda *args: calls.append(args))
    assert calls and calls[-1] == ("render", 3, 3)


def test_views_from_one_renderer_are_reproducible() -> None:
    shape = generate_shape("block", 0, seed=0)
    config = DatasetConfig(views_per_shape=2)
    with ShapeRenderer(config) as renderer:
        first = renderer.views(shape, np.random.default_rng(5))
        second = renderer.views(shape, np.random.default_rng(5))
    assert len(first) == 2
    assert all(np.array_equal(a, b) for a, b in zip(first, second, strict=True))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"per_variant": 0}, "per_variant: expected >= 1"),
        ({"max_points": 10}, "max_points: expected >= min_points"),
        ({"distance_range_m": (0.1, 1.0)}, "distance_range_m"),
        ({"elevation_range_deg": (10.0, 90.0)}, "elevation_range_deg"),
        ({"variants": ("spoon",)}, r"unknown \['spoon'\]"),
    ],
)
def test_bad_configs_raise(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(PerceptionError, match=message):
        DatasetConfig(**kwargs)  # type: ignore[arg-type]
