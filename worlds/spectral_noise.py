"""Composable measurement-noise corrupters for simulated spectra.

A corrupter maps a clean (K,) reflectance spectrum and an explicit ``numpy.random.Generator``
to a noisy copy; ``compose`` chains corrupters left to right. The defaults follow the real SCiO
scans in ``../shared/data/scio/everyday_objects.csv``: repeated scans of one object differ
mostly by an overall level of 2-10 % (probe distance and angle, spot), and the point-to-point
noise is 1e-4 to 2e-3 reflectance units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from toolsmith.worlds.errors import ScenarioError


class SpectrumCorrupter(Protocol):
    """Noise model: ``(clean (K,) values, rng) -> noisy (K,) values``; never mutates its input."""

    def __call__(
        self, values: NDArray[np.float64], rng: np.random.Generator
    ) -> NDArray[np.float64]:
        """Return a corrupted copy of ``values``."""
        ...


def _check_sigma(name: str, sigma: float) -> None:
    """Reject a negative or non-finite standard deviation."""
    if not (math.isfinite(sigma) and sigma >= 0.0):
        raise ScenarioError(f"{name}: sigma: expected a number >= 0, got {sigma}")


@dataclass(frozen=True)
class GaussianNoise:
    """Independent zero-mean Gaussian noise of ``sigma`` (reflectance units) per wavelength."""

    sigma: float

    def __post_init__(self) -> None:
        """Validate ``sigma``."""
        _check_sigma("GaussianNoise", self.sigma)

    def __call__(
        self, values: NDArray[np.float64], rng: np.random.Generator
    ) -> NDArray[np.float64]:
        """Return ``values`` plus white noise."""
        return values + rng.normal(0.0, self.sigma, size=values.shape)


@dataclass(frozen=True)
class Offset:
    """One additive baseline shift per reading, drawn from N(0, ``sigma``) (stray light)."""

    sigma: float

    def __post_init__(self) -> None:
        """Validate ``sigma``."""
        _check_sigma("Offset", self.sigma)

    def __call__(
        self, values: NDArray[np.float64], rng: np.random.Generator
    ) -> NDArray[np.float64]:
        """Return ``values`` shifted by one random offset."""
        return values + rng.normal(0.0, self.sigma)


@dataclass(frozen=True)
class Gain:
    """One multiplicative factor per reading, 1 + N(0, ``sigma``) (probe distance and tilt)."""

    sigma: float

    def __post_init__(self) -> None:
        """Validate ``sigma``."""
        _check_sigma("Gain", self.sigma)

    def __call__(
        self, values: NDArray[np.float64], rng: np.random.Generator
    ) -> NDArray[np.float64]:
        """Return ``values`` scaled by one random gain."""
        return values * (1.0 + rng.normal(0.0, self.sigma))


@dataclass(frozen=True)
class Clip:
    """Limit values to [``low``, ``high``]: a reflectance cannot be negative."""

    low: float = 0.0
    high: float = 1.0

    def __post_init__(self) -> None:
        """Validate the bounds."""
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low < self.high):
            raise ScenarioError(f"Clip: expected finite low < high, got {self.low}, {self.high}")

    def __call__(
        self, values: NDArray[np.float64], rng: np.random.Generator
    ) -> NDArray[np.float64]:
        """Return ``values`` clipped (``rng`` is unused)."""
        return np.clip(values, self.low, self.high)


@dataclass(frozen=True)
class Composed:
    """Corrupters applied in order, each to the previous one's output."""

    corrupters: tuple[SpectrumCorrupter, ...]

    def __call__(
        self, values: NDArray[np.float64], rng: np.random.Generator
    ) -> NDArray[np.float64]:
        """Return ``values`` passed through every corrupter."""
        out = np.array(values, dtype=np.float64)
        for corrupter in self.corrupters:
            out = corrupter(out, rng)
        return out


def compose(*corrupters: SpectrumCorrupter) -> Composed:
    """Return the corrupter that applies ``corrupters`` left to right."""
    return Composed(tuple(corrupters))


def default_corrupter() -> Composed:
    """Return the default SCiO-like noise: 5 % gain, 0.005 offset, 0.001 white noise, clipped."""
    return compose(Gain(0.05), Offset(0.005), GaussianNoise(0.001), Clip(0.0, 1.0))
