"""Training of the material and pierceability classifier, reproducibly from a seed.

The training data are real SCiO scans plus simulated readings (``perception.material.data``).
Both heads of the network (``perception.material.network``) are trained with class-balanced
losses, on one torch thread and a private random stream, and :class:`TrainingMetrics` records
what training did.
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import torch
from torch import nn

from toolsmith.perception.material.data import (
    MATERIAL_CLASSES,
    PIERCEABLE_CLASSES,
    build_training_set,
    data_version,
    load_real_scans,
)
from toolsmith.perception.material.model import MaterialModel
from toolsmith.perception.material.network import MaterialModelConfig, SpectrumNet
from toolsmith.perception.material.spectra import ScioTable, spectrum_features
from toolsmith.worlds.spectrometer import WAVELENGTHS_NM

__all__ = ["TrainingMetrics", "train_material_model"]


@dataclass(frozen=True)
class TrainingMetrics:
    """What training did.

    Attributes:
        seconds: Wall time of data generation plus training.
        class_counts: Training rows per class.
        real_objects: Real objects trained on.
        excluded_objects: Real objects held out.
        final_loss: Mean training loss of the last epoch.
        train_material_accuracy: Material accuracy on the training rows, after training.
        train_pierce_accuracy: Pierceability accuracy on the training rows, after training.
        data_version: Identity of the training data (see ``MaterialModel.data_version``).
    """

    seconds: float
    class_counts: Mapping[str, int]
    real_objects: tuple[str, ...]
    excluded_objects: tuple[str, ...]
    final_loss: float
    train_material_accuracy: float
    train_pierce_accuracy: float
    data_version: str

    def to_json(self) -> dict[str, object]:
        """Return the metrics as a JSON-ready dict."""
        return {
            "seconds": self.seconds,
            "class_counts": dict(self.class_counts),
            "real_objects": list(self.real_objects),
            "excluded_objects": list(self.excluded_objects),
            "final_loss": self.final_loss,
            "train_material_accuracy": self.train_material_accuracy,
            "train_pierce_accuracy": self.train_pierce_accuracy,
            "data_version": self.data_version,
        }


def _fit(
    net: SpectrumNet, features: torch.Tensor, labels: torch.Tensor, config: MaterialModelConfig
) -> float:
    """Train ``net`` in place with class-balanced losses; return the last epoch's mean loss."""
    counts = torch.bincount(labels, minlength=len(MATERIAL_CLASSES)).double()
    class_weight = torch.where(
        counts > 0, counts.sum() / (counts.clamp(min=1) * (counts > 0).sum()), 0.0
    )
    row_weight = class_weight[labels].float()
    pierce = torch.tensor(
        [MATERIAL_CLASSES[i] in PIERCEABLE_CLASSES for i in labels.tolist()]
    ).float()
    optimiser = torch.optim.Adam(
        net.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay
    )
    ce = nn.CrossEntropyLoss(weight=class_weight.float())
    bce = nn.BCEWithLogitsLoss(reduction="none")
    net.train()
    epoch_loss = 0.0
    for _ in range(config.epochs):
        order = torch.randperm(len(labels))
        epoch_loss = 0.0
        for start in range(0, len(labels), config.batch_size):
            batch = order[start : start + config.batch_size]
            material_logits, pierce_logits = net(features[batch])
            pierce_loss = (bce(pierce_logits, pierce[batch]) * row_weight[batch]).mean()
            loss = ce(material_logits, labels[batch]) + pierce_loss
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            epoch_loss += loss.item() * len(batch)
        epoch_loss /= len(labels)
    net.eval()
    return epoch_loss


@contextmanager
def _one_thread() -> Iterator[None]:
    """Run torch on one intra-op thread for the block, then restore the previous count.

    The network's matrices are tiny: splitting them over threads costs more in synchronisation
    than it saves, and on a loaded 2-core machine two threads trained 15x slower than one.
    """
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


def train_material_model(
    config: MaterialModelConfig,
    seed: int,
    *,
    real: ScioTable | None = None,
    exclude_objects: Sequence[str] = (),
) -> tuple[MaterialModel, TrainingMetrics]:
    """Train the material and pierceability classifier, reproducibly from ``seed``.

    Args:
        config: Model, schedule and data sizes.
        seed: Seed of the data noise, the simulated objects, the initial weights and the order.
        real: Real labelled scans; default: read ``config.data.real_scans_path`` (if present).
        exclude_objects: Real objects to hold out.

    Returns:
        The trained model and its training metrics.

    Raises:
        SpectrumError: If the real scans are malformed.
    """
    start = time.perf_counter()
    scans = load_real_scans(config.data) if real is None else real
    exclude = frozenset(exclude_objects)
    data = build_training_set(config.data, seed, scans, exclude)
    features = torch.from_numpy(
        spectrum_features(data.values, WAVELENGTHS_NM, config.preprocessing)
    ).float()
    labels = torch.from_numpy(data.labels)
    # A private RNG stream: the seed fixes the weights, dropout and batch order without
    # disturbing (or depending on) anyone else's use of torch's global generator.
    with torch.random.fork_rng(devices=[]), _one_thread():
        torch.manual_seed(seed)
        net = SpectrumNet(features.shape[1], config.hidden, config.dropout)
        net.feature_mean.copy_(features.mean(dim=0))
        net.feature_std.copy_(features.std(dim=0).clamp(min=1e-8))
        final_loss = _fit(net, features, labels, config)
    version = data_version(scans, exclude)
    model = MaterialModel(net, config, seed, version)
    probabilities, p_pierce = model.predict_batch(data.values)
    truth_pierce = np.array([MATERIAL_CLASSES[i] in PIERCEABLE_CLASSES for i in data.labels])
    real_objects = sorted(
        {o for o, origin in zip(data.objects, data.origins, strict=True) if origin == "real"}
    )
    metrics = TrainingMetrics(
        seconds=time.perf_counter() - start,
        class_counts=MappingProxyType(data.class_counts()),
        real_objects=tuple(real_objects),
        excluded_objects=tuple(sorted(exclude)),
        final_loss=final_loss,
        train_material_accuracy=float(np.mean(probabilities.argmax(axis=1) == data.labels)),
        train_pierce_accuracy=float(np.mean((p_pierce >= 0.5) == truth_pierce)),
        data_version=version,
    )
    return model, metrics
