"""Material and pierceability from a spectrum: a trained classifier, its answer, save and load.

A :class:`MaterialModel` wraps the network of ``perception.material.network`` (trained by
``perception.material.training``) and turns a spectrum's derivative features
(``perception.material.spectra``) into a 6-way material distribution and p(pierceable), a
:class:`MaterialPrediction`. Objects of no class (skin, food) still get a prediction among the
six. A model is saved as one small torch file: the state dict plus JSON metadata (classes,
wavelengths, preprocessing, seed, data version, config).
"""

from __future__ import annotations

import io
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np
import torch
from numpy.typing import NDArray

from toolsmith.perception.errors import SpectrumError
from toolsmith.perception.material.data import (
    MATERIAL_CLASSES,
    PIERCEABLE_CLASSES,
    TrainingDataConfig,
)
from toolsmith.perception.material.network import MaterialModelConfig, SpectrumNet
from toolsmith.perception.material.spectra import Preprocessing, spectrum_features
from toolsmith.worlds.files import write_atomic
from toolsmith.worlds.spectrometer import WAVELENGTHS_NM, SpectrumReading

__all__ = ["MaterialModel", "MaterialPrediction"]


MODEL_FORMAT = "toolsmith-material-model/1"


@dataclass(frozen=True)
class MaterialPrediction:
    """The classifier's answer for one spectrum.

    Attributes:
        probabilities: Class -> probability, over ``MATERIAL_CLASSES``; sums to 1.
        material: The most probable class.
        confidence: Its probability.
        p_pierceable: Probability that the object is pierceable, from the pierceability head.
    """

    probabilities: Mapping[str, float]
    material: str
    confidence: float
    p_pierceable: float

    def __post_init__(self) -> None:
        """Check the probabilities and freeze the mapping.

        Raises:
            SpectrumError: If the classes, the sum, the best class or a probability is wrong.
        """
        probabilities = {name: float(p) for name, p in self.probabilities.items()}
        if set(probabilities) != set(MATERIAL_CLASSES):
            raise SpectrumError(
                f"material prediction: expected classes {', '.join(MATERIAL_CLASSES)}, "
                f"got {', '.join(probabilities)}"
            )
        values = [*probabilities.values(), self.confidence, self.p_pierceable]
        if (
            not all(0.0 <= p <= 1.0 for p in values)
            or abs(sum(probabilities.values()) - 1.0) > 1e-4
        ):
            raise SpectrumError(
                "material prediction: probabilities must lie in [0, 1] and sum to 1"
            )
        best = max(probabilities, key=probabilities.__getitem__)
        if (
            probabilities[self.material] < probabilities[best]
            or self.confidence != probabilities[self.material]
        ):
            raise SpectrumError(
                f"material prediction: {self.material!r} with confidence {self.confidence} is "
                f"not the most probable class ({best!r}, {probabilities[best]})"
            )
        object.__setattr__(self, "probabilities", MappingProxyType(probabilities))

    @property
    def pierceable(self) -> bool:
        """Return whether ``p_pierceable`` is at least one half."""
        return self.p_pierceable >= 0.5


class MaterialModel:
    """A trained classifier: spectrum (331,) -> material probabilities and p(pierceable)."""

    def __init__(
        self, net: SpectrumNet, config: MaterialModelConfig, seed: int, data_version: str
    ) -> None:
        """Wrap a trained network.

        Args:
            net: The network, in eval mode.
            config: The configuration it was trained with.
            seed: Its training seed.
            data_version: Identity of its training data.
        """
        self._net = net.eval()
        self.config = config
        self.seed = seed
        self.data_version = data_version
        self.wavelengths_nm = WAVELENGTHS_NM
        self.classes = MATERIAL_CLASSES

    def predict_batch(
        self, values: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Return class probabilities and p(pierceable) of each spectrum.

        Args:
            values: (N, 331) or (331,) float64 reflectance at ``WAVELENGTHS_NM``.

        Returns:
            (N, 6) probabilities in ``MATERIAL_CLASSES`` order and (N,) p(pierceable).

        Raises:
            SpectrumError: On a wrong shape or non-finite values.
        """
        features = spectrum_features(values, self.wavelengths_nm, self.config.preprocessing)
        with torch.no_grad():
            material_logits, pierce_logits = self._net(torch.from_numpy(features).float())
            probabilities = torch.softmax(material_logits.double(), dim=1)
            p_pierce = torch.sigmoid(pierce_logits.double())
        return probabilities.numpy(), p_pierce.numpy()

    def predict(self, spectrum_values: NDArray[np.float64]) -> MaterialPrediction:
        """Classify one spectrum.

        Args:
            spectrum_values: (331,) float64 reflectance at ``WAVELENGTHS_NM`` (740-1070 nm).

        Returns:
            The prediction.

        Raises:
            SpectrumError: If the spectrum is not (331,) finite values.
        """
        array = np.asarray(spectrum_values, dtype=np.float64)
        if array.shape != self.wavelengths_nm.shape:
            raise SpectrumError(
                f"material model: expected a spectrum of shape {self.wavelengths_nm.shape}, "
                f"got {array.shape}"
            )
        probabilities, p_pierce = self.predict_batch(array)
        row = {name: float(p) for name, p in zip(self.classes, probabilities[0], strict=True)}
        best = max(row, key=row.__getitem__)
        return MaterialPrediction(row, best, row[best], float(p_pierce[0]))

    def predict_reading(self, reading: SpectrumReading) -> MaterialPrediction:
        """Classify a spectrometer reading, checking that its wavelengths are the model's.

        Raises:
            SpectrumError: If the reading's wavelengths differ from ``WAVELENGTHS_NM``.
        """
        if reading.wavelengths_nm.shape != self.wavelengths_nm.shape or not np.allclose(
            reading.wavelengths_nm, self.wavelengths_nm
        ):
            raise SpectrumError(
                "material model: the reading's wavelengths are not 740-1070 nm at 1 nm"
            )
        return self.predict(reading.values)

    def metadata(self) -> dict[str, object]:
        """Return the JSON metadata stored with the weights."""
        return {
            "format": MODEL_FORMAT,
            "classes": list(self.classes),
            "pierceable": sorted(PIERCEABLE_CLASSES),
            "wavelengths_nm": [float(w) for w in self.wavelengths_nm],
            "preprocessing": self.config.preprocessing.to_json(),
            "seed": self.seed,
            "data_version": self.data_version,
            "config": self.config.to_json(),
        }

    def save(self, path: Path) -> None:
        """Write the state dict and the JSON metadata to one small torch file.

        Raises:
            FileAccessError: If the file cannot be written (the path and the reason named).
        """
        payload = {
            "metadata_json": json.dumps(self.metadata()),
            "state_dict": self._net.state_dict(),
        }
        buffer = io.BytesIO()
        torch.save(payload, buffer)
        write_atomic(Path(path), buffer.getvalue())

    @classmethod
    def load(cls, path: Path) -> MaterialModel:
        """Read a model written by ``save``.

        Raises:
            SpectrumError: If the file is missing, not such a model, or of another format.
        """
        payload = _read_payload(path)
        metadata = _parse_metadata(payload, path.name)
        config = _config_from_json(metadata["config"], path.name)
        net = SpectrumNet(WAVELENGTHS_NM.size, config.hidden, config.dropout)
        state = payload["state_dict"]
        if not isinstance(state, dict):
            raise SpectrumError(f"{path.name}: expected a state dict of weights")
        try:
            net.load_state_dict(state)
        except (RuntimeError, KeyError, TypeError) as exc:
            raise SpectrumError(
                f"{path.name}: weights do not fit the stored config: {exc}"
            ) from None
        seed, version = metadata["seed"], metadata["data_version"]
        if not (isinstance(seed, int) and isinstance(version, str)):
            raise SpectrumError(
                f"{path.name}: metadata: seed must be an int, data_version a string"
            )
        return cls(net, config, seed, version)


def _read_payload(path: Path) -> dict[str, object]:
    """Return the dict stored in a model file."""
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except OSError as exc:
        raise SpectrumError(f"{path.name}: cannot read: {exc.strerror}") from exc
    except Exception as exc:  # torch raises many types for a file that is not its format
        raise SpectrumError(
            f"{path.name}: not a material model file ({type(exc).__name__})"
        ) from exc
    if not isinstance(payload, dict) or not {"metadata_json", "state_dict"} <= payload.keys():
        raise SpectrumError(
            f"{path.name}: not a material model file (expected metadata and weights)"
        )
    return payload


def _parse_metadata(payload: Mapping[str, object], source: str) -> dict[str, object]:
    """Return the checked metadata of a model file."""
    text = payload["metadata_json"]
    try:
        metadata = json.loads(text) if isinstance(text, str) else None
    except json.JSONDecodeError as exc:
        raise SpectrumError(f"{source}: metadata: invalid JSON: {exc.msg}") from None
    if not isinstance(metadata, dict) or metadata.get("format") != MODEL_FORMAT:
        found = metadata.get("format") if isinstance(metadata, dict) else None
        raise SpectrumError(f"{source}: metadata: expected format {MODEL_FORMAT!r}, got {found!r}")
    if metadata.get("classes") != list(MATERIAL_CLASSES):
        raise SpectrumError(
            f"{source}: metadata: classes {metadata.get('classes')} are not "
            f"{list(MATERIAL_CLASSES)}"
        )
    wavelengths = metadata.get("wavelengths_nm")
    if not isinstance(wavelengths, list) or not np.allclose(
        np.array(wavelengths, dtype=float), WAVELENGTHS_NM
    ):
        raise SpectrumError(f"{source}: metadata: wavelengths_nm are not 740-1070 nm at 1 nm")
    for key in ("seed", "data_version", "config"):
        if key not in metadata:
            raise SpectrumError(f"{source}: metadata: missing {key!r}")
    return metadata


def _config_from_json(data: object, source: str) -> MaterialModelConfig:
    """Return the training config stored in a model file."""
    if not isinstance(data, dict):
        raise SpectrumError(f"{source}: metadata: config must be an object")
    fields = dict(data)
    try:
        data_fields = dict(fields["data"])
        path = data_fields["real_scans_path"]
        data_fields["real_scans_path"] = None if path is None else Path(path)
        fields["data"] = TrainingDataConfig(**data_fields)
        fields["preprocessing"] = Preprocessing.from_json(fields["preprocessing"])
        fields["hidden"] = tuple(int(w) for w in fields["hidden"])
        return MaterialModelConfig(**fields)
    except (KeyError, TypeError, ValueError) as exc:
        raise SpectrumError(f"{source}: metadata: config: {exc}") from None
