"""The simulated SCiO spectrometer: a clean-spectrum sensor function plus a noise corrupter.

Foam, plastic and ceramic objects look like real objects: each catalogue object is tied, by a
stable hash of its name and the seed, to one real object of its material in the SCiO file, and
every reading draws one of that real object's scans. Wood, metal, paper and food, which the
file lacks, come from ``worlds.spectral_models`` with parameters drawn once per object. Then
the corrupter (``worlds.spectral_noise``) adds the measurement noise. Without the file every
material uses the parametric models.
"""

from __future__ import annotations

import hashlib
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.foreign import held_out_names, load_foreign
from toolsmith.worlds.materials import MATERIALS
from toolsmith.worlds.scenario import SensorFaults
from toolsmith.worlds.scio import SCIO_WAVELENGTHS_NM, ScanLibrary, load_scio_scans
from toolsmith.worlds.spectral_models import PARAMETRIC_MODELS
from toolsmith.worlds.spectral_noise import SpectrumCorrupter, default_corrupter

__all__ = [
    "DEFAULT_SCANS_PATH",
    "SCAN_MATERIALS",
    "WAVELENGTHS_NM",
    "LyingSpectrometer",
    "Spectrometer",
    "SpectrumReading",
    "SpectrumSensor",
    "load_scio_scans",
    "stable_hash",
]

logger = logging.getLogger(__name__)

WAVELENGTHS_NM = SCIO_WAVELENGTHS_NM
"""(331,) float64 wavelengths (nm) of every reading: 740 to 1070 at 1 nm."""

SCAN_MATERIALS: tuple[str, ...] = ("foam", "plastic", "ceramic")
"""Materials whose spectra come from the real SCiO scans when the file is present."""

DEFAULT_SCANS_PATH = (
    Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "scio" / "everyday_objects.csv"
)
"""``../shared/data/scio/everyday_objects.csv`` relative to the project root."""


def _frozen(array: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return a read-only float64 copy."""
    copy = np.array(array, dtype=np.float64)
    copy.setflags(write=False)
    return copy


@dataclass(frozen=True, eq=False)
class SpectrumReading:
    """One spectrometer reading.

    Attributes:
        wavelengths_nm: (K,) float64, strictly increasing wavelengths in nm.
        values: (K,) float64 reflectance (about 0 to 1, unitless) at those wavelengths.
    """

    wavelengths_nm: NDArray[np.float64]
    values: NDArray[np.float64]

    def __post_init__(self) -> None:
        """Check shapes and finiteness and store read-only copies.

        Raises:
            ScenarioError: If the arrays are not 1-D of equal length, finite, and increasing.
        """
        wavelengths = np.asarray(self.wavelengths_nm, dtype=np.float64)
        values = np.asarray(self.values, dtype=np.float64)
        if wavelengths.ndim != 1 or values.shape != wavelengths.shape or wavelengths.size < 2:
            raise ScenarioError(
                f"SpectrumReading: expected wavelengths_nm and values of one shape (K,), K >= 2; "
                f"got {wavelengths.shape} and {values.shape}"
            )
        if not (np.all(np.isfinite(wavelengths)) and np.all(np.isfinite(values))):
            raise ScenarioError("SpectrumReading: non-finite wavelength or value")
        if np.any(np.diff(wavelengths) <= 0.0):
            raise ScenarioError("SpectrumReading: wavelengths_nm must be strictly increasing")
        object.__setattr__(self, "wavelengths_nm", _frozen(wavelengths))
        object.__setattr__(self, "values", _frozen(values))


class SpectrumSensor(Protocol):
    """Anything that returns a spectrum for an object of a given true material."""

    def read(self, material: str, object_name: str) -> SpectrumReading:
        """Return one reading of ``object_name``, made of ``material``."""
        ...


def stable_hash(*parts: object) -> int:
    """Return a 64-bit hash of ``parts``' string forms, the same in every process and run."""
    text = "\x1f".join(str(part) for part in parts)
    return int.from_bytes(hashlib.blake2b(text.encode("utf-8"), digest_size=8).digest(), "big")


def _group_by_object(library: ScanLibrary) -> dict[str, dict[str, list[NDArray[np.float64]]]]:
    """Return material -> real object -> its scans, for the scan-backed materials."""
    grouped: dict[str, dict[str, list[NDArray[np.float64]]]] = {}
    for material in SCAN_MATERIALS:
        for name, values in library.get(material, []):
            grouped.setdefault(material, {}).setdefault(name, []).append(values)
    return grouped


class Spectrometer:
    """The simulated spectrometer.

    Reading object X for the n-th time uses a generator seeded by (seed, material, X, n), so
    readings are reproducible whatever else was read before.
    """

    def __init__(
        self,
        scans_path: Path | None = DEFAULT_SCANS_PATH,
        seed: int = 0,
        corrupter: SpectrumCorrupter | None = None,
        model_only: frozenset[str] | None = None,
    ) -> None:
        """Load the real scans (if any) and set up the noise.

        Args:
            scans_path: SCiO export with the real scans; None for parametric models only. A
                path that does not exist logs a warning and falls back to the models.
            seed: Seed of every random choice.
            corrupter: Measurement noise; default ``default_corrupter()``.
            model_only: Objects whose spectra always come from the parametric models; default
                the test-only foreign objects (:func:`worlds.foreign.held_out_names`): the real
                scans are the material model's training rows, so an object no model may train
                on never reads as one of them.

        Raises:
            ScenarioError: If the scans file exists but is malformed.
        """
        self.seed = seed
        self.corrupter = default_corrupter() if corrupter is None else corrupter
        self._reads: dict[tuple[str, str], int] = {}
        self._scans: dict[str, dict[str, list[NDArray[np.float64]]]] = {}
        self._model_only = frozenset(
            held_out_names(load_foreign()) if model_only is None else model_only
        )
        if scans_path is None:
            logger.info("spectrometer: no scans file given; every material uses its model")
        elif not scans_path.is_file():
            logger.warning(
                "spectrometer: %s is absent; foam, plastic and ceramic use parametric models",
                scans_path,
            )
        else:
            self._scans = _group_by_object(load_scio_scans(scans_path))

    def source(self, material: str, object_name: str) -> str:
        """Return the spectrum's origin: ``scan:<real object>`` or ``model:<material>``."""
        self._check_material(material)
        real = self._real_object(material, object_name)
        return f"scan:{real}" if real is not None else f"model:{material}"

    def clean_spectrum(
        self, material: str, object_name: str, rng: np.random.Generator
    ) -> NDArray[np.float64]:
        """Return a noise-free (331,) spectrum of the object (the sensor function).

        Args:
            material: True material.
            object_name: Catalogue name.
            rng: Chooses which scan of the real object is seen (unused by the models).

        Returns:
            (331,) float64 reflectance.
        """
        self._check_material(material)
        real = self._real_object(material, object_name)
        if real is not None:
            scans = self._scans[material][real]
            return np.array(scans[int(rng.integers(len(scans)))], dtype=np.float64)
        params_rng = np.random.default_rng(stable_hash("model", self.seed, material, object_name))
        return PARAMETRIC_MODELS[material].sample(WAVELENGTHS_NM, params_rng)

    def read(self, material: str, object_name: str) -> SpectrumReading:
        """Return one noisy reading of ``object_name``.

        Args:
            material: The object's true material (a key of ``worlds.materials.MATERIALS``).
            object_name: The object's catalogue name.

        Returns:
            The reading at ``WAVELENGTHS_NM``.

        Raises:
            ScenarioError: On an unknown material (the valid ones are listed).
        """
        count = self._reads.get((material, object_name), 0)
        rng = np.random.default_rng([stable_hash("read", self.seed, material, object_name), count])
        clean = self.clean_spectrum(material, object_name, rng)
        self._reads[(material, object_name)] = count + 1
        return SpectrumReading(WAVELENGTHS_NM, self.corrupter(clean, rng))

    def _real_object(self, material: str, object_name: str) -> str | None:
        """Return the real scanned object standing in for ``object_name``, if any."""
        objects = self._scans.get(material)
        if not objects or object_name in self._model_only:
            return None
        names = sorted(objects)
        return names[stable_hash("object", self.seed, material, object_name) % len(names)]

    @staticmethod
    def _check_material(material: str) -> None:
        """Raise on a material with no spectral model."""
        if material not in MATERIALS or material not in PARAMETRIC_MODELS:
            valid = ", ".join(sorted(PARAMETRIC_MODELS))
            raise ScenarioError(f"spectrometer: unknown material {material!r} (valid: {valid})")


class LyingSpectrometer:
    """A spectrometer that reads some objects as another material (failure injection).

    Reading object X of true material M returns ``inner``'s reading of X as the material
    ``faults.sensed_material(X, M)``, so a lied-about object gets a genuine spectrum of the lie,
    with the inner sensor's noise.

    Args:
        inner: The sensor that produces the readings.
        faults: Which objects read as which material.
    """

    def __init__(self, inner: SpectrumSensor, faults: SensorFaults) -> None:
        self.inner = inner
        self.faults = faults

    def read(self, material: str, object_name: str) -> SpectrumReading:
        """Return one reading of ``object_name`` as the material the faults say it reads as.

        Raises:
            ScenarioError: On an unknown material (from the inner sensor).
        """
        return self.inner.read(self.faults.sensed_material(object_name, material), object_name)
