"""Shape fitness models: partial point cloud -> p(part suits action) for the seven outputs.

Two kinds, both ending in seven sigmoid outputs (``shape_labels.OUTPUTS``), trained by
:mod:`perception.shape.training` with binary cross-entropy on the soft geometric labels:

- ``esf_mlp``: the paper's model, the 640-value ESF descriptor (``perception.esf``) into an
  MLP. ESF is scale-invariant, but the labels depend on absolute size (a coin is not a disc), so
  the log of the cloud's three principal extents (m) is appended unless ``with_extents`` is off.
- ``pointnet``: a small PointNet (Qi et al. 2017): a shared per-point MLP, a max pool, and an
  MLP head that also sees the log extents. Clouds are put in their principal-axes frame first
  (:func:`perception.shape.features.canonical_points`), so world, camera and scan frames give
  the same input.

The networks are in :mod:`perception.shape.networks`, their inputs in
:mod:`perception.shape.features`. A model file is one torch file holding the state dict and JSON
metadata (kind, config, seed, data version, feature statistics), read back with
:func:`load_shape_model`.
"""

from __future__ import annotations

import io
import json
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.esf import ESF_LENGTH
from toolsmith.perception.model_folder import DEFAULT_MODELS_DIR, read_model_folder
from toolsmith.perception.shape.features import (
    canonical_points,
    esf_features,
    log_extents,
    sample_points,
)
from toolsmith.perception.shape.labels import OUTPUTS
from toolsmith.perception.shape.networks import (
    EsfMlpConfig,
    EsfNet,
    PointNet,
    PointNetConfig,
    TrainSchedule,
)
from toolsmith.worlds.files import write_atomic

MODEL_FORMAT = "toolsmith-shape-model/1"


class ShapeModel(ABC):
    """A trained shape-fitness model: partial cloud -> p(suits) per output.

    Attributes:
        kind: ``"esf_mlp"`` or ``"pointnet"``.
        seed: Training seed.
        data_version: Identity of the training data.
    """

    kind: ClassVar[str]

    def __init__(
        self, net: nn.Module, config: EsfMlpConfig | PointNetConfig, seed: int, data_version: str
    ) -> None:
        self.net = net.eval()
        self.seed = seed
        self.data_version = data_version
        self._config = config

    @abstractmethod
    def predict_batch(self, clouds: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
        """Return (K, 7) float64 probabilities in ``OUTPUTS`` order for K clouds (m, any frame).

        Raises:
            PointCloudError: If a cloud is not (N, 3) finite with N >= 3.
        """

    def predict(self, points: NDArray[np.float64]) -> Mapping[str, float]:
        """Return p(part suits action) per output name for one (N, 3) cloud (m, any frame).

        Raises:
            PointCloudError: If the cloud is not (N, 3) finite with N >= 3.
        """
        row = self.predict_batch([points])[0]
        return {name: float(value) for name, value in zip(OUTPUTS, row, strict=True)}

    def metadata(self) -> dict[str, object]:
        """Return the JSON metadata stored with the weights."""
        return {
            "format": MODEL_FORMAT,
            "kind": self.kind,
            "outputs": list(OUTPUTS),
            "seed": self.seed,
            "data_version": self.data_version,
            "config": asdict(self._config),
        }

    def save(self, path: Path) -> None:
        """Write the state dict and JSON metadata to one torch file, atomically.

        Raises:
            FileAccessError: If the file cannot be written (the path and the reason named).
        """
        payload = {
            "metadata_json": json.dumps(self.metadata()),
            "state_dict": self.net.state_dict(),
        }
        buffer = io.BytesIO()
        torch.save(payload, buffer)
        write_atomic(Path(path), buffer.getvalue())


class EsfMlpModel(ShapeModel):
    """ESF (+ log extents) -> MLP."""

    kind = "esf_mlp"

    def __init__(self, net: EsfNet, config: EsfMlpConfig, seed: int, data_version: str) -> None:
        super().__init__(net, config, seed, data_version)
        self.config = config

    def features(self, clouds: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
        """Return the (K, 640 or 643) input features of K clouds (ESF seeded by cloud position)."""
        return esf_features(clouds, self.config, seed=0)

    def predict_batch(self, clouds: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
        """Return (K, 7) probabilities for K clouds (m, any frame)."""
        return self.predict_features(self.features(clouds))

    def predict_features(self, features: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return (K, 7) probabilities for precomputed (K, F) features."""
        with torch.no_grad():
            logits = self.net(torch.as_tensor(features, dtype=torch.float32))
        return torch.sigmoid(logits).double().numpy()


class PointNetModel(ShapeModel):
    """A small PointNet on canonical points."""

    kind = "pointnet"

    def __init__(self, net: PointNet, config: PointNetConfig, seed: int, data_version: str) -> None:
        super().__init__(net, config, seed, data_version)
        self.config = config

    def predict_batch(self, clouds: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
        """Return (K, 7) probabilities for K clouds, averaged over ``predict_draws`` resamplings."""
        canonical = [canonical_points(c) for c in clouds]
        extents = torch.as_tensor(
            np.array([log_extents(c) for c in canonical]), dtype=torch.float32
        )
        rng = np.random.default_rng(0)
        total = np.zeros((len(clouds), len(OUTPUTS)))
        with torch.no_grad():
            for _ in range(self.config.predict_draws):
                batch = sample_points(canonical, self.config.points, rng)
                total += torch.sigmoid(self.net(batch, extents)).double().numpy()
        return total / self.config.predict_draws


KINDS: tuple[str, ...] = ("esf_mlp", "pointnet")
"""The model kinds, in the order training tries them."""


def load_shape_model(path: Path) -> ShapeModel:
    """Read a model written by :meth:`ShapeModel.save`.

    Raises:
        PerceptionError: If the file is missing, not a shape model, or its weights do not fit.
    """
    try:
        payload = torch.load(Path(path), map_location="cpu", weights_only=True)
    except Exception as exc:
        # torch.load reports a damaged or foreign file with many exception types.
        raise PerceptionError(f"{path}: not a shape model: {exc}") from exc
    try:
        meta = json.loads(payload["metadata_json"])
        kind, config_data = meta["kind"], meta["config"]
        seed, version = int(meta["seed"]), str(meta["data_version"])
    except (KeyError, TypeError, ValueError) as exc:
        raise PerceptionError(f"{path}: not a shape model: {exc}") from exc
    if meta.get("format") != MODEL_FORMAT or kind not in KINDS:
        raise PerceptionError(
            f"{path}: expected format {MODEL_FORMAT} of kind {' or '.join(KINDS)}, "
            f"got {meta.get('format')!r} {kind!r}"
        )
    model: ShapeModel
    try:
        schedule = TrainSchedule(**config_data.pop("schedule"))
        if kind == "esf_mlp":
            esf_config = EsfMlpConfig(**_tuples(config_data), schedule=schedule)
            width = ESF_LENGTH + (3 if esf_config.with_extents else 0)
            model = EsfMlpModel(EsfNet(width, esf_config), esf_config, seed, version)
        else:
            net_config = PointNetConfig(**_tuples(config_data), schedule=schedule)
            model = PointNetModel(PointNet(net_config), net_config, seed, version)
    except (KeyError, TypeError, AttributeError) as exc:
        raise PerceptionError(f"{path}: bad model config: {exc}") from None
    try:
        model.net.load_state_dict(payload["state_dict"])
    except (RuntimeError, KeyError, TypeError) as exc:
        raise PerceptionError(f"{path}: weights do not fit the stored config: {exc}") from None
    return model


def load_default_shape_model() -> ShapeModel:
    """Read the shipped default model, the shape model the shipped folder's manifest names.

    Raises:
        PerceptionError: If the shipped folder has no manifest or the model is missing (train
            it with ``perception.training.train_perception("perception/models", "default")``).
    """
    try:
        folder = read_model_folder(DEFAULT_MODELS_DIR)
    except PerceptionError as exc:
        raise PerceptionError(
            f"{exc}; no default shape model: train one with "
            "perception.training.train_perception(out_dir=perception/models, config='default')"
        ) from None
    return load_shape_model(folder.shape_file)


def _tuples(data: Mapping[str, Any]) -> dict[str, Any]:
    """Return ``data`` with JSON lists turned back into tuples."""
    return {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
