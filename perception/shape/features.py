"""Shape-model inputs: clouds in their principal-axes frame, log extents, ESF rows, samples.

Clouds are put in their principal-axes frame first (:func:`canonical_points`), so world, camera
and scan frames give the same input. ESF is scale-invariant, but the labels depend on absolute
size (a coin is not a disc), so the log of the cloud's three principal extents (m,
:func:`log_extents`) goes with it (:func:`esf_features`). The PointNet sees fixed-size point
samples of the canonical cloud (:func:`sample_points`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from numpy.typing import NDArray

from toolsmith.perception.errors import PointCloudError
from toolsmith.perception.esf import ESF_LENGTH, esf_descriptor
from toolsmith.perception.shape.networks import EsfMlpConfig

_POINT_SCALE_M = 0.1
"""PointNet inputs are canonical coordinates divided by this (m): parts span about +-1."""


def _check_cloud(points: NDArray[np.float64], minimum: int = 3) -> NDArray[np.float64]:
    """Return ``points`` as (N, 3) float64 or raise PointCloudError."""
    array = np.asarray(points, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 3 or len(array) < minimum:
        raise PointCloudError(f"expected (N, 3) points with N >= {minimum}, got {array.shape}")
    if not np.isfinite(array).all():
        raise PointCloudError("points must be finite")
    return array


def canonical_points(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return a cloud centred and rotated into its principal axes.

    Axis 0 has the largest variance, axis 2 the smallest; each axis's sign makes the third
    moment along it non-negative, so the frame does not depend on the input frame.

    Args:
        points: (N, 3) float64, m, any frame, N >= 3.

    Returns:
        (N, 3) float64, m, principal-axes frame, centroid at the origin.

    Raises:
        PointCloudError: If the points are not (N, 3) finite with N >= 3.
    """
    centred = _check_cloud(points) - np.mean(points, axis=0)
    _, vectors = np.linalg.eigh(centred.T @ centred)
    aligned = centred @ vectors[:, ::-1]
    signs = np.where(np.sum(aligned**3, axis=0) < 0, -1.0, 1.0)
    return np.asarray(aligned * signs, dtype=np.float64)


def log_extents(canonical: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the (3,) log of the side lengths (m, floored at 1 mm) of a canonical cloud's box."""
    sides = np.max(canonical, axis=0) - np.min(canonical, axis=0)
    return np.log(np.maximum(sides, 1e-3))


def esf_features(
    clouds: Sequence[NDArray[np.float64]], config: EsfMlpConfig, seed: int, start: int = 0
) -> NDArray[np.float64]:
    """Return (K, F) ESF-model features: ESF (640) then, with ``with_extents``, log extents (3).

    Cloud ``k``'s ESF is sampled from a generator seeded by ``(seed, start + k)``, so a list
    split into pieces gives the same rows as the whole list.

    Raises:
        PointCloudError: If a cloud is unusable (its index is named).
    """
    width = ESF_LENGTH + (3 if config.with_extents else 0)
    rows = np.empty((len(clouds), width))
    for k, cloud in enumerate(clouds):
        try:
            canonical = canonical_points(cloud)
            rows[k, :ESF_LENGTH] = esf_descriptor(
                canonical, np.random.default_rng([seed, start + k]), config.esf_samples
            )
        except PointCloudError as exc:
            raise PointCloudError(f"cloud {k}: {exc}") from exc
        if config.with_extents:
            rows[k, ESF_LENGTH:] = log_extents(canonical)
    return rows


def sample_points(
    canonical: Sequence[NDArray[np.float64]], count: int, rng: np.random.Generator
) -> torch.Tensor:
    """Return (K, count, 3) scaled points drawn with replacement from each canonical cloud."""
    rows = [c[rng.integers(0, len(c), count)] for c in canonical]
    return torch.as_tensor(np.array(rows) / _POINT_SCALE_M, dtype=torch.float32)
