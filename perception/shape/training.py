"""Training of the shape fitness models: BCE on soft labels with a cosine learning rate.

:func:`train_esf_mlp` fits the ESF + MLP model on precomputed features
(:func:`perception.shape.features.esf_features`); :func:`train_pointnet` fits the PointNet on
clouds, resampling points and mirroring axes every epoch. Each seeds its own torch generator, so
a seed gives the same weights whatever else uses torch, and runs on
:data:`DEFAULT_TORCH_THREADS` threads unless told otherwise.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.shape.features import canonical_points, log_extents, sample_points
from toolsmith.perception.shape.labels import check_label_rows
from toolsmith.perception.shape.models import EsfMlpModel, PointNetModel
from toolsmith.perception.shape.networks import (
    EsfMlpConfig,
    EsfNet,
    PointNet,
    PointNetConfig,
    TrainSchedule,
)

DEFAULT_TORCH_THREADS = 1
"""Threads torch uses while training. The project's machine has two shared vCPUs; there two
intra-op threads trained the PointNet about half as fast as one (measured), so one is the
default and the other core renders or computes ESF in worker processes."""


@contextmanager
def _torch_threads(count: int) -> Iterator[None]:
    """Run the block with ``count`` torch intra-op threads, then restore the previous count."""
    if count < 1:
        raise PerceptionError(f"threads: expected >= 1, got {count}")
    previous = torch.get_num_threads()
    torch.set_num_threads(count)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


StepCallback = Callable[[str, int, int], None]
"""Called as ``progress(stage, epochs_done, epochs_total)``."""


def _fit(
    net: nn.Module,
    make_batch: Callable[[NDArray[np.int64], np.random.Generator], tuple[torch.Tensor, ...]],
    labels: torch.Tensor,
    schedule: TrainSchedule,
    rng: np.random.Generator,
    progress: StepCallback | None,
    stage: str,
) -> float:
    """Train ``net`` in place with BCE on soft labels and a cosine learning rate.

    Returns:
        The last epoch's mean loss.
    """
    count = len(labels)
    steps = schedule.epochs * -(-count // schedule.batch_size)
    optimiser = torch.optim.Adam(
        net.parameters(), lr=schedule.learning_rate, weight_decay=schedule.weight_decay
    )
    cosine = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, max(steps, 1))
    loss_fn = nn.BCEWithLogitsLoss()
    net.train()
    epoch_loss = 0.0
    for epoch in range(schedule.epochs):
        order = rng.permutation(count)
        epoch_loss = 0.0
        for start in range(0, count, schedule.batch_size):
            index = order[start : start + schedule.batch_size]
            loss = loss_fn(net(*make_batch(index, rng)), labels[index])
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            cosine.step()
            epoch_loss += float(loss.item()) * len(index)
        epoch_loss /= max(count, 1)
        if progress is not None:
            progress(stage, epoch + 1, schedule.epochs)
    net.eval()
    return epoch_loss


def train_esf_mlp(
    features: NDArray[np.float64],
    labels: NDArray[np.float32],
    config: EsfMlpConfig,
    seed: int,
    data_version: str,
    progress: StepCallback | None = None,
    threads: int = DEFAULT_TORCH_THREADS,
) -> EsfMlpModel:
    """Train the ESF + MLP model on precomputed features (see ``shape_features.esf_features``).

    Args:
        features: (K, F) features of the training clouds.
        labels: (K, 7) soft labels.
        config: Model and schedule.
        seed: Seeds the weights, dropout and batch order.
        data_version: Recorded in the model.
        progress: Called after each epoch as ``progress("esf_mlp", epoch, epochs)``.
        threads: Torch threads while training (restored afterwards).

    Returns:
        The trained model.

    Raises:
        PerceptionError: If features and labels disagree in length or there are none.
    """
    check_label_rows(len(features), labels)
    x = torch.as_tensor(features, dtype=torch.float32)
    y = torch.as_tensor(labels, dtype=torch.float32)
    with _torch_threads(threads), torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        net = EsfNet(x.shape[1], config)
        net.mean.copy_(x.mean(dim=0))
        net.std.copy_(x.std(dim=0).clamp(min=1e-6))
        rng = np.random.default_rng(seed)
        _fit(net, lambda index, _: (x[index],), y, config.schedule, rng, progress, "esf_mlp")
    return EsfMlpModel(net, config, seed, data_version)


def train_pointnet(
    clouds: Sequence[NDArray[np.float64]],
    labels: NDArray[np.float32],
    config: PointNetConfig,
    seed: int,
    data_version: str,
    progress: StepCallback | None = None,
    threads: int = DEFAULT_TORCH_THREADS,
) -> PointNetModel:
    """Train the PointNet on clouds, resampling points and mirroring axes every epoch.

    Args:
        clouds: K (N_k, 3) clouds, m, any frame.
        labels: (K, 7) soft labels.
        config: Model and schedule.
        seed: Seeds the weights, dropout, sampling and batch order.
        data_version: Recorded in the model.
        progress: Called after each epoch as ``progress("pointnet", epoch, epochs)``.
        threads: Torch threads while training (restored afterwards).

    Returns:
        The trained model.

    Raises:
        PerceptionError: If clouds and labels disagree in length or there are none.
    """
    check_label_rows(len(clouds), labels)
    canonical = [canonical_points(c) for c in clouds]
    extents = torch.as_tensor(np.array([log_extents(c) for c in canonical]), dtype=torch.float32)
    y = torch.as_tensor(labels, dtype=torch.float32)

    def batch(index: NDArray[np.int64], rng: np.random.Generator) -> tuple[torch.Tensor, ...]:
        points = sample_points([canonical[i] for i in index], config.points, rng)
        flips = rng.random((len(index), 1, 3)) < config.flip_probability
        signs = torch.as_tensor(np.where(flips, -1.0, 1.0), dtype=torch.float32)
        return points * signs, extents[index]

    with _torch_threads(threads), torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        net = PointNet(config)
        net.extent_mean.copy_(extents.mean(dim=0))
        net.extent_std.copy_(extents.std(dim=0).clamp(min=1e-3))
        _fit(net, batch, y, config.schedule, np.random.default_rng(seed), progress, "pointnet")
    return PointNetModel(net, config, seed, data_version)
