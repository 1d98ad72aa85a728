"""Train every perception model from data the project generates, and write them with a manifest.

:func:`train_perception` renders the synthetic shape data (``perception.shape.dataset``),
trains both shape-model kinds on the seen variants, scores them on the held-out (unseen)
variants, keeps the better one as ``shape_model.pt``, and runs the extra trainers of
:data:`EXTRA_TRAINERS` (the material and pierceability classifier) into the same folder. The
folder's ``manifest.json`` records the data version and fingerprint, the seed, the config, the
metrics of every model, the choice and the seconds of each stage.

Configurations: ``default`` (the shipped models; about four minutes of work on the project's
2-core machine, longer when it is shared) and
``fast`` (tests; seconds).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from multiprocessing import get_context
from pathlib import Path
from types import MappingProxyType
from typing import Protocol

import numpy as np
import torch
from numpy.typing import NDArray

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.model_folder import (
    MATERIAL_MODEL_FILE,
    SHAPE_MODEL_FILE,
    ModelEntry,
    ModelManifest,
    ShapeSection,
    shape_kind_file,
    write_manifest,
)
from toolsmith.perception.shape.dataset import (
    DATA_VERSION,
    DatasetConfig,
    ProgressCallback,
    ShapeDataset,
    build_dataset,
)
from toolsmith.perception.shape.features import esf_features
from toolsmith.perception.shape.labels import OUTPUTS
from toolsmith.perception.shape.metrics import shape_metrics
from toolsmith.perception.shape.models import KINDS, ShapeModel
from toolsmith.perception.shape.networks import EsfMlpConfig, PointNetConfig, TrainSchedule
from toolsmith.perception.shape.training import DEFAULT_TORCH_THREADS, train_esf_mlp, train_pointnet
from toolsmith.perception.shape.variants import HELD_OUT_VARIANTS
from toolsmith.worlds.worker_pool import worker_pool

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrainingConfig:
    """What :func:`train_perception` generates and trains.

    Attributes:
        name: The config's name, recorded in the manifest.
        dataset: The synthetic shape data.
        esf_mlp: The ESF + MLP model.
        pointnet: The PointNet model.
        kinds: Which shape-model kinds to train and compare.
        workers: Processes for rendering and ESF (1: in this process).
        torch_threads: Torch threads while training.
    """

    name: str
    dataset: DatasetConfig
    esf_mlp: EsfMlpConfig = field(default_factory=EsfMlpConfig)
    pointnet: PointNetConfig = field(default_factory=PointNetConfig)
    kinds: tuple[str, ...] = KINDS
    workers: int = 2
    torch_threads: int = DEFAULT_TORCH_THREADS

    def __post_init__(self) -> None:
        """Reject unknown kinds and a non-positive worker count."""
        unknown = [k for k in self.kinds if k not in KINDS]
        if unknown or not self.kinds:
            raise PerceptionError(
                f"TrainingConfig: kinds: expected some of {KINDS}, got {self.kinds}"
            )
        if min(self.workers, self.torch_threads) < 1:
            raise PerceptionError(
                "TrainingConfig: workers and torch_threads: expected >= 1, "
                f"got {self.workers} and {self.torch_threads}"
            )

    def to_json(self) -> dict[str, object]:
        """Return the config as JSON-ready data."""
        return {
            "name": self.name,
            "dataset": self.dataset.to_json(),
            "esf_mlp": asdict(self.esf_mlp),
            "pointnet": asdict(self.pointnet),
            "kinds": list(self.kinds),
            "workers": self.workers,
            "torch_threads": self.torch_threads,
        }


_FAST_VARIANTS = ("square_plate", "long_block", "bowl", "square_stick", "tray", "round_stick")
"""The fast config's variants: flat plates, blocks, vessels and sticks, two of them held out."""

CONFIGS: Mapping[str, TrainingConfig] = MappingProxyType(
    {
        "default": TrainingConfig(
            "default",
            DatasetConfig(per_variant=40, views_per_shape=6),
            EsfMlpConfig(esf_samples=5000, schedule=TrainSchedule(epochs=120, batch_size=128)),
            PointNetConfig(
                points=128,
                widths=(32, 64, 128),
                head=(64,),
                schedule=TrainSchedule(epochs=40, batch_size=64),
            ),
        ),
        "fast": TrainingConfig(
            "fast",
            DatasetConfig(
                per_variant=4, views_per_shape=3, variants=_FAST_VARIANTS, max_points=512
            ),
            EsfMlpConfig(
                hidden=(32,),
                esf_samples=600,
                schedule=TrainSchedule(epochs=40, batch_size=16, learning_rate=3e-3),
            ),
            PointNetConfig(
                points=64,
                widths=(16, 32),
                head=(16,),
                predict_draws=2,
                schedule=TrainSchedule(epochs=50, batch_size=16, learning_rate=3e-3),
            ),
            workers=1,
        ),
    }
)
"""The named configurations."""


def get_config(name: str) -> TrainingConfig:
    """Return the configuration called ``name``.

    Raises:
        PerceptionError: If there is none (the message lists the valid names).
    """
    if name not in CONFIGS:
        raise PerceptionError(f"unknown training config {name!r} (valid: {', '.join(CONFIGS)})")
    return CONFIGS[name]


class ExtraTrainer(Protocol):
    """Trains one more perception model into the output folder and describes it.

    This is the plug point for models other than shape fitness; :data:`EXTRA_TRAINERS` lists
    the ones :func:`train_perception` runs by default.
    """

    def __call__(self, out_dir: Path, config_name: str, seed: int) -> Mapping[str, object]:
        """Train with the named config and ``seed``; write files under ``out_dir``.

        Returns:
            The model's manifest entry: at least ``"file"`` (relative to ``out_dir``) and
            ``"metrics"``, JSON-ready.
        """
        ...


def train_material(out_dir: Path, config_name: str, seed: int) -> Mapping[str, object]:
    """Train the material and pierceability classifier (``perception.material.training``).

    ``fast`` uses the material model's ``FAST_CONFIG``; any other name its default config.

    Returns:
        ``{"file": "material_model.pt", "metrics": ..., "config": ...}``.
    """
    from toolsmith.perception.material.network import FAST_CONFIG, MaterialModelConfig
    from toolsmith.perception.material.training import train_material_model

    config = FAST_CONFIG if config_name == "fast" else MaterialModelConfig()
    model, metrics = train_material_model(config, seed)
    model.save(out_dir / MATERIAL_MODEL_FILE)
    return {"file": MATERIAL_MODEL_FILE, "metrics": metrics.to_json(), "config": config.to_json()}


EXTRA_TRAINERS: Mapping[str, ExtraTrainer] = MappingProxyType({"material": train_material})
"""Models trained after the shape models, by manifest key. Register new ones here."""


@dataclass(frozen=True)
class TrainingReport:
    """What :func:`train_perception` wrote.

    Attributes:
        out_dir: The output folder.
        manifest: The manifest, as written to ``out_dir/manifest.json``.
        chosen: The kind kept as ``shape_model.pt``.
        models: The trained shape models by kind.
    """

    out_dir: Path
    manifest: ModelManifest
    chosen: str
    models: Mapping[str, ShapeModel]


def train_perception(
    out_dir: Path,
    config: TrainingConfig | str = "default",
    seed: int = 0,
    progress: ProgressCallback | None = None,
    extra_trainers: Mapping[str, ExtraTrainer] | None = None,
) -> TrainingReport:
    """Generate the data, train and compare the shape models, train the extras, write a manifest.

    Args:
        out_dir: Folder for the model files and ``manifest.json`` (created if missing).
        config: A :class:`TrainingConfig` or the name of one in :data:`CONFIGS`.
        seed: Seeds the data, the weights and the sampling; equal seeds give equal models.
        progress: Called as ``progress(stage, done, total)`` by every stage.
        extra_trainers: Models to train besides shape; default :data:`EXTRA_TRAINERS`.

    Returns:
        The report; the files are in ``out_dir``.

    Raises:
        PerceptionError: On an unknown config name or if the data lack held-out clouds.
    """
    cfg = get_config(config) if isinstance(config, str) else config
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    seconds: dict[str, float] = {}
    clock = time.perf_counter()
    data = build_dataset(_with_workers(cfg), seed, progress)
    seconds["data"] = time.perf_counter() - clock
    train, held_out = data.subset(~data.held_out), data.subset(data.held_out)
    if len(train) == 0 or len(held_out) == 0:
        raise PerceptionError(
            f"config {cfg.name!r}: needs clouds of seen and held-out variants, got "
            f"{len(train)} and {len(held_out)}"
        )
    version = f"{DATA_VERSION}:{data.fingerprint()[:16]}"
    results = {
        kind: _train_kind(kind, cfg, train, held_out, seed, version, seconds, progress)
        for kind in cfg.kinds
    }
    chosen = _choose(results)
    for kind, (model, _) in results.items():
        model.save(out / shape_kind_file(kind))
    results[chosen][0].save(out / SHAPE_MODEL_FILE)
    extras = _train_extras(out, cfg.name, seed, extra_trainers, seconds, progress)
    seconds["total"] = time.perf_counter() - started
    manifest = _manifest(
        cfg, seed, data, train, held_out, version, results, chosen, extras, seconds
    )
    write_manifest(out, manifest)
    logger.info(
        "trained perception models into %s in %.0f s (shape: %s)", out, seconds["total"], chosen
    )
    return TrainingReport(out, manifest, chosen, {k: m for k, (m, _) in results.items()})


def _with_workers(config: TrainingConfig) -> DatasetConfig:
    """Return the dataset config with the training config's worker count."""
    return replace(config.dataset, workers=config.workers)


def _train_kind(
    kind: str,
    cfg: TrainingConfig,
    train: ShapeDataset,
    held_out: ShapeDataset,
    seed: int,
    version: str,
    seconds: dict[str, float],
    progress: ProgressCallback | None,
) -> tuple[ShapeModel, dict[str, object]]:
    """Train one kind; return it with its metrics on the training and held-out clouds."""
    clock = time.perf_counter()
    if kind == "esf_mlp":
        train_x = _parallel_esf(train.clouds(), cfg.esf_mlp, seed, cfg.workers, progress)
        held_x = _parallel_esf(held_out.clouds(), cfg.esf_mlp, seed + 1, cfg.workers, progress)
        seconds["esf_features"] = time.perf_counter() - clock
        clock = time.perf_counter()
        esf = train_esf_mlp(
            train_x, train.labels, cfg.esf_mlp, seed, version, progress, cfg.torch_threads
        )
        train_p, held_p = esf.predict_features(train_x), esf.predict_features(held_x)
        model: ShapeModel = esf
    else:
        model = train_pointnet(
            train.clouds(), train.labels, cfg.pointnet, seed, version, progress, cfg.torch_threads
        )
        train_p, held_p = (
            model.predict_batch(train.clouds()),
            model.predict_batch(held_out.clouds()),
        )
    seconds[kind] = time.perf_counter() - clock
    metrics: dict[str, object] = {
        "held_out": shape_metrics(held_p, held_out.labels),
        "train": shape_metrics(train_p, train.labels),
        "held_out_by_variant": _by_variant(held_p, held_out),
    }
    return model, metrics


def _by_variant(probabilities: NDArray[np.float64], data: ShapeDataset) -> dict[str, object]:
    """Return the mean predicted and mean labelled value per output for each variant."""
    table: dict[str, object] = {}
    for i, name in enumerate(data.variant_names):
        rows = data.variant == i
        if rows.any():
            table[name] = {
                out: {
                    "predicted": round(float(probabilities[rows, j].mean()), 4),
                    "label": round(float(data.labels[rows, j].mean()), 4),
                }
                for j, out in enumerate(OUTPUTS)
            }
    return table


def _choose(results: Mapping[str, tuple[ShapeModel, dict[str, object]]]) -> str:
    """Return the kind with the best held-out mean AUC (then accuracy; then the first)."""

    def key(kind: str) -> tuple[float, float]:
        held = results[kind][1]["held_out"]
        assert isinstance(held, dict)
        auc = held["mean_auc"]
        return (-1.0 if auc is None else float(auc), float(held["mean_accuracy"]))

    return max(results, key=key)


def _esf_chunk(
    clouds: Sequence[NDArray[np.float64]], config: EsfMlpConfig, seed: int, start: int
) -> NDArray[np.float64]:
    """ESF features of ``clouds``, the first being cloud ``start`` (run in a worker)."""
    return esf_features(clouds, config, seed, start)


def _parallel_esf(
    clouds: Sequence[NDArray[np.float64]],
    config: EsfMlpConfig,
    seed: int,
    workers: int,
    progress: ProgressCallback | None,
) -> NDArray[np.float64]:
    """Return the ESF features of ``clouds`` computed in ``workers`` processes."""
    size = 100
    starts = list(range(0, len(clouds), size))
    pieces = [clouds[s : s + size] for s in starts]
    rows: list[NDArray[np.float64]] = []

    def collect(part: NDArray[np.float64]) -> None:
        rows.append(part)
        if progress is not None:
            progress("esf", sum(len(r) for r in rows), len(clouds))

    if workers == 1:
        for piece, start in zip(pieces, starts, strict=True):
            collect(_esf_chunk(piece, config, seed, start))
    else:
        # Its workers die with this process; an interrupt cancels the rest and kills them at once.
        with worker_pool(workers, get_context("spawn")) as pool:
            n = len(pieces)
            for part in pool.map(_esf_chunk, pieces, [config] * n, [seed] * n, starts):
                collect(part)
    return np.concatenate(rows) if rows else np.zeros((0, 0))


def _train_extras(
    out: Path,
    config_name: str,
    seed: int,
    trainers: Mapping[str, ExtraTrainer] | None,
    seconds: dict[str, float],
    progress: ProgressCallback | None,
) -> dict[str, ModelEntry]:
    """Run the extra trainers; return their manifest entries by name."""
    chosen = EXTRA_TRAINERS if trainers is None else trainers
    entries: dict[str, ModelEntry] = {}
    for i, (name, trainer) in enumerate(chosen.items()):
        clock = time.perf_counter()
        entries[name] = ModelEntry.from_json(
            dict(trainer(out, config_name, seed)), f"extra trainer {name!r}: extra.{name}."
        )
        seconds[name] = time.perf_counter() - clock
        if progress is not None:
            progress("extra", i + 1, len(chosen))
    return entries


def _manifest(
    cfg: TrainingConfig,
    seed: int,
    data: ShapeDataset,
    train: ShapeDataset,
    held_out: ShapeDataset,
    version: str,
    results: Mapping[str, tuple[ShapeModel, dict[str, object]]],
    chosen: str,
    extras: Mapping[str, ModelEntry],
    seconds: Mapping[str, float],
) -> ModelManifest:
    """Return the manifest."""
    variants = sorted(set(data.variant_names))
    return ModelManifest(
        config_name=cfg.name,
        seed=seed,
        data_version=version,
        data_generator=DATA_VERSION,
        data_fingerprint=data.fingerprint(),
        torch_version=torch.__version__,
        config=cfg.to_json(),
        dataset={
            "clouds": len(data),
            "train_clouds": len(train),
            "held_out_clouds": len(held_out),
            "train_variants": [v for v in variants if v not in HELD_OUT_VARIANTS],
            "held_out_variants": [v for v in variants if v in HELD_OUT_VARIANTS],
            "points": len(data.points),
        },
        shape=ShapeSection(
            outputs=tuple(OUTPUTS),
            chosen=chosen,
            selection="highest mean AUC over the outputs on the held-out variants",
            file=SHAPE_MODEL_FILE,
            kinds={
                kind: ModelEntry(shape_kind_file(kind), metrics)
                for kind, (_, metrics) in results.items()
            },
        ),
        extra=dict(extras),
        seconds={k: round(v, 2) for k, v in seconds.items()},
    )
