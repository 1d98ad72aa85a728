"""Shape-fitness networks: the torch modules and the configs they are built from.

Both networks end in seven logits, one per output of ``shape_labels.OUTPUTS``:

- :class:`EsfNet`: standardised ESF features (plus log extents) into an MLP
  (:class:`EsfMlpConfig`).
- :class:`PointNet`: a small PointNet (Qi et al. 2017): a shared per-point MLP, a max pool, and
  an MLP head that also sees the log extents (:class:`PointNetConfig`).

:class:`TrainSchedule` holds the optimiser settings both configs carry.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import torch
from torch import nn

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.shape.labels import OUTPUTS


@dataclass(frozen=True)
class TrainSchedule:
    """Optimiser settings shared by both kinds.

    Attributes:
        epochs: Passes over the training clouds.
        batch_size: Clouds per step.
        learning_rate: Adam step size.
        weight_decay: Adam L2 penalty.
    """

    epochs: int = 40
    batch_size: int = 64
    learning_rate: float = 1e-3
    weight_decay: float = 1e-4

    def __post_init__(self) -> None:
        """Reject non-positive sizes and rates."""
        if (
            min(self.epochs, self.batch_size) < 1
            or self.learning_rate <= 0
            or self.weight_decay < 0
        ):
            raise PerceptionError(f"TrainSchedule: expected positive sizes and rates, got {self}")


@dataclass(frozen=True)
class EsfMlpConfig:
    """The ESF + MLP model.

    Attributes:
        hidden: Hidden layer widths.
        dropout: Dropout after each hidden layer.
        esf_samples: Triangles per ESF descriptor (PCL uses 20000; fewer is faster, noisier).
        with_extents: Append the log principal extents to the descriptor.
        schedule: Optimiser settings.
    """

    hidden: tuple[int, ...] = (128, 64)
    dropout: float = 0.1
    esf_samples: int = 5000
    with_extents: bool = True
    schedule: TrainSchedule = TrainSchedule(epochs=80, batch_size=128)


@dataclass(frozen=True)
class PointNetConfig:
    """The PointNet model.

    Attributes:
        points: Points sampled per cloud (with replacement when a cloud has fewer).
        widths: Widths of the shared per-point MLP; the last is the global feature size.
        head: Hidden widths of the head.
        dropout: Dropout in the head.
        flip_probability: Chance, per axis and cloud, of mirroring the canonical frame in
            training (principal-axis signs are ambiguous for symmetric parts).
        predict_draws: Resamplings averaged at prediction.
        schedule: Optimiser settings.
    """

    points: int = 256
    widths: tuple[int, ...] = (64, 128, 256)
    head: tuple[int, ...] = (128,)
    dropout: float = 0.1
    flip_probability: float = 0.25
    predict_draws: int = 4
    schedule: TrainSchedule = TrainSchedule()


def _mlp(sizes: Sequence[int], dropout: float) -> list[nn.Module]:
    """Return Linear-ReLU(-Dropout) layers through ``sizes``."""
    layers: list[nn.Module] = []
    for fan_in, fan_out in itertools.pairwise(sizes):
        layers += [nn.Linear(fan_in, fan_out), nn.ReLU()]
        if dropout > 0:
            layers.append(nn.Dropout(dropout))
    return layers


class EsfNet(nn.Module):
    """Standardised features -> MLP -> 7 logits."""

    mean: torch.Tensor
    std: torch.Tensor

    def __init__(self, n_features: int, config: EsfMlpConfig) -> None:
        super().__init__()
        self.register_buffer("mean", torch.zeros(n_features))
        self.register_buffer("std", torch.ones(n_features))
        sizes = (n_features, *config.hidden)
        self.body = nn.Sequential(*_mlp(sizes, config.dropout), nn.Linear(sizes[-1], len(OUTPUTS)))

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        """Return (B, 7) logits for (B, F) features."""
        return self.body((features - self.mean) / self.std)


class PointNet(nn.Module):
    """(B, N, 3) points and (B, 3) log extents (standardised inside) -> 7 logits."""

    extent_mean: torch.Tensor
    extent_std: torch.Tensor

    def __init__(self, config: PointNetConfig) -> None:
        super().__init__()
        self.register_buffer("extent_mean", torch.zeros(3))
        self.register_buffer("extent_std", torch.ones(3))
        widths = (3, *config.widths)
        self.shared = nn.Sequential(*_mlp(widths, 0.0))
        head = (widths[-1] + 3, *config.head)
        self.head = nn.Sequential(*_mlp(head, config.dropout), nn.Linear(head[-1], len(OUTPUTS)))

    def forward(self, points: torch.Tensor, extents: torch.Tensor) -> torch.Tensor:
        """Return (B, 7) logits for (B, N, 3) scaled points and (B, 3) log extents."""
        pooled = self.shared(points).max(dim=1).values
        scaled = (extents - self.extent_mean) / self.extent_std
        return self.head(torch.cat([pooled, scaled], dim=1))
