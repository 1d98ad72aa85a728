"""Training spectra for the material classifier: real SCiO scans plus simulated readings.

- Real SCiO scans of ``../shared/data/scio/everyday_objects.csv`` for foam, plastic and
  ceramic, each with ``real_augment`` noisy copies from the world's measurement-noise model
  (``worlds.spectral_noise.default_corrupter``). That is what the simulated spectrometer returns
  for a catalogue object of those materials (a real scan plus that noise), built here from the
  table directly so that a held-out object can be kept out of training entirely.
- Simulated readings for every class the real scans lack (wood, metal, paper; all six without
  the file): ``worlds.spectrometer.Spectrometer`` without scans, so its parametric reflectance
  models, reading the catalogue's objects of that material and further synthetic objects.

The skin scans of the SCiO file (hand, forearm) and the catalogue's ``organic`` (food) objects
are left out: neither is one of the six classes, and forcing them into one would teach the
model a wrong label.
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

from toolsmith.perception.errors import SpectrumError
from toolsmith.perception.material.spectra import ScioTable, read_scio_csv
from toolsmith.worlds.catalogue import load_catalogue
from toolsmith.worlds.materials import MATERIALS
from toolsmith.worlds.spectral_noise import default_corrupter
from toolsmith.worlds.spectrometer import (
    DEFAULT_SCANS_PATH,
    WAVELENGTHS_NM,
    Spectrometer,
    stable_hash,
)

logger = logging.getLogger(__name__)

MATERIAL_CLASSES: tuple[str, ...] = ("plastic", "wood", "metal", "foam", "paper", "ceramic")
"""The classifier's classes, in output order."""

PIERCEABLE_CLASSES: frozenset[str] = frozenset(
    name for name in MATERIAL_CLASSES if MATERIALS[name].pierceable
)
"""Classes a screwdriver can pierce (foam, paper), as ``worlds.materials`` says."""

SIM_DATA_VERSION = "sim-v1"
"""Version of the simulated-data recipe; bump it when the recipe changes."""


@dataclass(frozen=True)
class TrainingDataConfig:
    """Where the training spectra come from and how many there are.

    Attributes:
        real_augment: Noisy copies of each real training scan.
        sim_objects_per_material: Simulated objects per model-backed class (catalogue objects
            first, then synthetic ones; at least the catalogue's).
        sim_readings_per_object: Readings of each simulated object.
        real_scans_path: SCiO export with the real scans, or None for simulated data only.
    """

    real_augment: int = 3
    sim_objects_per_material: int = 30
    sim_readings_per_object: int = 10
    real_scans_path: Path | None = DEFAULT_SCANS_PATH

    def __post_init__(self) -> None:
        """Validate the sizes.

        Raises:
            SpectrumError: On a negative augmentation or fewer than one object or reading.
        """
        if (
            self.real_augment < 0
            or min(self.sim_objects_per_material, self.sim_readings_per_object) < 1
        ):
            raise SpectrumError(
                "training data config: expected real_augment >= 0 and at least one simulated "
                f"object and reading, got {self.real_augment}, {self.sim_objects_per_material}, "
                f"{self.sim_readings_per_object}"
            )

    def to_json(self) -> dict[str, object]:
        """Return the settings as a JSON-ready dict."""
        path = None if self.real_scans_path is None else str(self.real_scans_path)
        return {
            "real_augment": self.real_augment,
            "sim_objects_per_material": self.sim_objects_per_material,
            "sim_readings_per_object": self.sim_readings_per_object,
            "real_scans_path": path,
        }


@dataclass(frozen=True, eq=False)
class SpectrumDataset:
    """Labelled spectra.

    Attributes:
        values: (N, 331) float64 reflectance at ``WAVELENGTHS_NM``.
        labels: (N,) int64 index into ``MATERIAL_CLASSES``.
        objects: Object name of each row (real or simulated).
        origins: ``real``, ``real+noise`` or ``model`` per row.
    """

    values: NDArray[np.float64]
    labels: NDArray[np.int64]
    objects: tuple[str, ...]
    origins: tuple[str, ...]

    def __post_init__(self) -> None:
        """Check the shapes.

        Raises:
            SpectrumError: If the fields do not have one entry per row.
        """
        n = len(self.objects)
        if self.values.shape != (n, WAVELENGTHS_NM.size) or self.labels.shape != (n,):
            raise SpectrumError(f"dataset: expected {n} rows of {WAVELENGTHS_NM.size} values")
        if len(self.origins) != n:
            raise SpectrumError(f"dataset: expected {n} origins, got {len(self.origins)}")

    def class_counts(self) -> dict[str, int]:
        """Return rows per class."""
        counts = np.bincount(self.labels, minlength=len(MATERIAL_CLASSES))
        return {name: int(c) for name, c in zip(MATERIAL_CLASSES, counts, strict=True)}


@lru_cache(maxsize=1)
def _catalogue_names() -> Mapping[str, tuple[str, ...]]:
    """Return material -> the catalogue's object names of that material."""
    grouped = load_catalogue().trainable().by_material()
    return MappingProxyType({m: tuple(s.name for s in specs) for m, specs in grouped.items()})


def _real_rows(
    real: ScioTable, config: TrainingDataConfig, seed: int, exclude: frozenset[str]
) -> tuple[list[NDArray[np.float64]], list[int], list[str], list[str]]:
    """Return the usable real scans and their noisy copies: (values, labels, objects, origins)."""
    grid = real.wavelengths_nm
    if grid.shape != WAVELENGTHS_NM.shape or not np.allclose(grid, WAVELENGTHS_NM):
        raise SpectrumError(f"{real.source}: expected the SCiO grid 740-1070 nm at 1 nm")
    corrupter = default_corrupter()
    values: list[NDArray[np.float64]] = []
    labels: list[int] = []
    objects: list[str] = []
    origins: list[str] = []
    for row, (name, material) in enumerate(zip(real.object_names, real.materials, strict=True)):
        if material not in MATERIAL_CLASSES or name in exclude:
            continue
        scan = real.values[row]
        copies = [scan]
        for k in range(config.real_augment):
            rng = np.random.default_rng(stable_hash("augment", seed, name, real.lines[row], k))
            copies.append(corrupter(scan, rng))
        values.extend(copies)
        labels.extend([MATERIAL_CLASSES.index(material)] * len(copies))
        objects.extend([name] * len(copies))
        origins.extend(["real"] + ["real+noise"] * config.real_augment)
    return values, labels, objects, origins


def _simulated_rows(
    materials: Sequence[str], config: TrainingDataConfig, seed: int
) -> tuple[list[NDArray[np.float64]], list[int], list[str]]:
    """Return simulated readings of ``materials``: (values, labels, objects)."""
    spectrometer = Spectrometer(scans_path=None, seed=seed)
    values: list[NDArray[np.float64]] = []
    labels: list[int] = []
    objects: list[str] = []
    for material in materials:
        names = list(_catalogue_names().get(material, ()))
        extra = max(0, config.sim_objects_per_material - len(names))
        names += [f"sim_{material}_{i:03d}" for i in range(extra)]
        for name in names:
            for _ in range(config.sim_readings_per_object):
                values.append(spectrometer.read(material, name).values)
                labels.append(MATERIAL_CLASSES.index(material))
                objects.append(name)
    return values, labels, objects


def build_training_set(
    config: TrainingDataConfig,
    seed: int,
    real: ScioTable | None,
    exclude_objects: frozenset[str] = frozenset(),
) -> SpectrumDataset:
    """Return the real (and noisy real) scans plus simulated readings of the missing classes.

    Args:
        config: Data sizes.
        seed: Seed of the noise and of the simulated objects.
        real: Real labelled scans, or None for simulated data only.
        exclude_objects: Real objects to leave out (for leave-one-object-out evaluation).

    Returns:
        The dataset, real rows first.

    Raises:
        SpectrumError: If the real scans are not on the SCiO grid.
    """
    values, labels, objects, origins = (
        _real_rows(real, config, seed, exclude_objects) if real is not None else ([], [], [], [])
    )
    present = {MATERIAL_CLASSES[label] for label in labels}
    missing = [m for m in MATERIAL_CLASSES if m not in present]
    sim_values, sim_labels, sim_objects = _simulated_rows(missing, config, seed)
    return SpectrumDataset(
        np.array(values + sim_values, dtype=np.float64).reshape(-1, WAVELENGTHS_NM.size),
        np.array(labels + sim_labels, dtype=np.int64),
        tuple(objects + sim_objects),
        tuple(origins + ["model"] * len(sim_values)),
    )


def data_version(real: ScioTable | None, exclude: frozenset[str]) -> str:
    """Return a short identity of the real scans used plus the simulation recipe."""
    if real is None:
        return f"sim-only+{SIM_DATA_VERSION}"
    digest = hashlib.sha256(np.ascontiguousarray(real.values).tobytes())
    digest.update("\x1f".join(real.object_names).encode("utf-8"))
    held_out = f"-{','.join(sorted(exclude))}" if exclude else ""
    return f"{real.source}:{digest.hexdigest()[:12]}{held_out}+{SIM_DATA_VERSION}"


def load_real_scans(config: TrainingDataConfig) -> ScioTable | None:
    """Return the configured real scans, or None (with a warning) when the file is absent."""
    path = config.real_scans_path
    if path is None:
        return None
    if not path.is_file():
        logger.warning("material data: %s is absent; training on simulated spectra only", path)
        return None
    return read_scio_csv(path)
