"""The material classifier's network and its settings: an MLP with two heads.

The network standardises the derivative features (``perception.material.spectra``) with training-set
statistics, then a small MLP trunk feeds a 6-way material head and a pierceability head
(pierceable = foam or paper, from ``worlds.materials``). :class:`MaterialModelConfig` holds its
size, the preprocessing, the training data and the schedule, and is stored with every model.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import torch
from torch import nn

from toolsmith.perception.errors import SpectrumError
from toolsmith.perception.material.data import MATERIAL_CLASSES, TrainingDataConfig
from toolsmith.perception.material.spectra import Preprocessing

__all__ = ["FAST_CONFIG", "MaterialModelConfig", "SpectrumNet"]


@dataclass(frozen=True)
class MaterialModelConfig:
    """Model size, training schedule and training data of the material classifier.

    Attributes:
        preprocessing: Spectrum to features.
        data: Training spectra.
        hidden: Widths of the MLP trunk's hidden layers.
        dropout: Dropout after each hidden layer.
        epochs: Passes over the training set.
        batch_size: Minibatch size.
        learning_rate: Adam step size.
        weight_decay: Adam L2 penalty.
    """

    preprocessing: Preprocessing = field(default_factory=Preprocessing)
    data: TrainingDataConfig = field(default_factory=TrainingDataConfig)
    hidden: tuple[int, ...] = (64, 32)
    dropout: float = 0.2
    epochs: int = 60
    batch_size: int = 128
    learning_rate: float = 1e-3
    weight_decay: float = 1e-4

    def __post_init__(self) -> None:
        """Validate the settings.

        Raises:
            SpectrumError: On a non-positive size or rate, or a dropout outside [0, 1).
        """
        if min(self.epochs, self.batch_size) < 1 or not self.hidden or min(self.hidden) < 1:
            raise SpectrumError(
                f"material model config: expected epochs, batch_size and hidden widths >= 1, "
                f"got {self.epochs}, {self.batch_size}, {self.hidden}"
            )
        if not (0.0 <= self.dropout < 1.0 and self.learning_rate > 0.0 and self.weight_decay >= 0):
            raise SpectrumError(
                "material model config: expected dropout in [0, 1), learning_rate > 0 and "
                f"weight_decay >= 0, got {self.dropout}, {self.learning_rate}, {self.weight_decay}"
            )

    def to_json(self) -> dict[str, object]:
        """Return the settings as a JSON-ready dict."""
        return {
            "preprocessing": self.preprocessing.to_json(),
            "data": self.data.to_json(),
            "hidden": list(self.hidden),
            "dropout": self.dropout,
            "epochs": self.epochs,
            "batch_size": self.batch_size,
            "learning_rate": self.learning_rate,
            "weight_decay": self.weight_decay,
        }


FAST_CONFIG = MaterialModelConfig(
    data=TrainingDataConfig(real_augment=0, sim_objects_per_material=8, sim_readings_per_object=4),
    hidden=(32,),
    dropout=0.1,
    epochs=40,
    learning_rate=3e-3,
)
"""A small configuration for tests: trains in under a second once torch is warm."""


class SpectrumNet(nn.Module):
    """Standardisation, an MLP trunk, a material head and a pierceability head."""

    feature_mean: torch.Tensor
    feature_std: torch.Tensor

    def __init__(self, n_features: int, hidden: Sequence[int], dropout: float) -> None:
        super().__init__()
        self.register_buffer("feature_mean", torch.zeros(n_features))
        self.register_buffer("feature_std", torch.ones(n_features))
        layers: list[nn.Module] = []
        width = n_features
        for size in hidden:
            layers += [nn.Linear(width, size), nn.ReLU(), nn.Dropout(dropout)]
            width = size
        self.trunk = nn.Sequential(*layers)
        self.material_head = nn.Linear(width, len(MATERIAL_CLASSES))
        self.pierce_head = nn.Linear(width, 1)

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Return (material logits (N, 6), pierceable logit (N,))."""
        hidden = self.trunk((features - self.feature_mean) / self.feature_std)
        return self.material_head(hidden), self.pierce_head(hidden).squeeze(-1)
