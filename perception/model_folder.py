"""The perception model folder: its file layout and ``manifest.json``, written and read here.

A model folder holds ``shape_model.pt`` (the chosen shape model), ``shape_model_<kind>.pt`` (each
kind trained), ``material_model.pt`` and ``manifest.json``, written by
:func:`toolsmith.perception.training.train_perception` through :func:`write_manifest`. The
manifest names the model files (``shape.file``, ``extra.<name>.file``); readers find the files
through it (:func:`read_model_folder`), never by guessing names. :class:`ModelManifest` is the
manifest as one typed value; keys are written in the order training always wrote them and absent
fields stay absent, so the shipped manifest read and written again is byte-identical.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from toolsmith.perception.errors import PerceptionError
from toolsmith.worlds.errors import FileAccessError
from toolsmith.worlds.files import read_text, write_atomic

DEFAULT_MODELS_DIR = Path(__file__).resolve().parent / "models"
"""The models shipped with toolsmith (trained by ``toolsmith train``)."""

MANIFEST_FILE = "manifest.json"
"""The manifest's name inside a model folder."""

MANIFEST_FORMAT = "toolsmith-perception-manifest/1"
"""The manifest's ``format`` field."""

SHAPE_MODEL_FILE = "shape_model.pt"
"""The chosen shape model, in the folder; each kind is also kept as :func:`shape_kind_file`."""

MATERIAL_MODEL_FILE = "material_model.pt"
"""The material model, in the folder (the manifest's ``extra.material.file``)."""


def shape_kind_file(kind: str) -> str:
    """Return the file each trained shape model kind is kept under: ``shape_model_<kind>.pt``."""
    return f"shape_model_{kind}.pt"


JsonObject = Mapping[str, object]
"""A JSON object of the manifest kept as written (configs, dataset counts, metrics)."""


def _object(data: object, where: str) -> dict[str, Any]:
    """Return ``data`` as a JSON object, or raise naming ``where``."""
    if not isinstance(data, dict):
        raise PerceptionError(
            f"{where.rstrip(': .')}: expected an object, got {type(data).__name__}"
        )
    return data


def _check_keys(data: Mapping[str, object], allowed: tuple[str, ...], where: str) -> None:
    """Refuse keys not in ``allowed``."""
    unknown = [k for k in data if k not in allowed]
    if unknown:
        raise PerceptionError(f"{where}{unknown[0]}: unknown field (known: {', '.join(allowed)})")


def _typed(data: Mapping[str, object], key: str, kind: type | tuple[type, ...], where: str) -> Any:
    """Return field ``key`` (None when absent) after checking it is a ``kind``."""
    value = data.get(key)
    if value is not None and (not isinstance(value, kind) or isinstance(value, bool)):
        raise PerceptionError(f"{where}{key}: expected {_kind_name(kind)}, got {value!r}")
    return value


def _kind_name(kind: type | tuple[type, ...]) -> str:
    """Return a JSON kind for messages."""
    names = {str: "a string", int: "an integer", dict: "an object", list: "a list"}
    kinds = kind if isinstance(kind, tuple) else (kind,)
    return " or ".join(names.get(k, k.__name__) for k in kinds)


def _file_name(data: Mapping[str, object], where: str) -> str:
    """Return the non-empty ``file`` field."""
    value = data.get("file")
    if not isinstance(value, str) or not value:
        raise PerceptionError(f"{where}file: expected a file name, got {value!r}")
    return value


@dataclass(frozen=True)
class ModelEntry:
    """One model file the manifest names: a shape kind's or an extra model's.

    Attributes:
        file: The file, relative to the folder.
        metrics: Its training metrics as written (None when absent).
        config: Its training config as written (extra models; None when absent).
    """

    file: str
    metrics: JsonObject | None = None
    config: JsonObject | None = None

    def __post_init__(self) -> None:
        """Check the file name.

        Raises:
            PerceptionError: On an empty file name.
        """
        if not isinstance(self.file, str) or not self.file:
            raise PerceptionError(f"file: expected a file name, got {self.file!r}")

    def to_json(self) -> dict[str, object]:
        """Return the entry as written (absent fields left out)."""
        out: dict[str, object] = {"file": self.file}
        if self.metrics is not None:
            out["metrics"] = self.metrics
        if self.config is not None:
            out["config"] = self.config
        return out

    @classmethod
    def from_json(cls, data: object, where: str) -> ModelEntry:
        """Return the entry read from its JSON object.

        Raises:
            PerceptionError: On a missing file name or a mistyped field (``WHEREFIELD: why``;
                ``where`` is the file and the entry's dotted field, ``manifest.json: extra.x.``).
        """
        entry = _object(data, where)
        _check_keys(entry, ("file", "metrics", "config"), where)
        return cls(_file_name(entry, where), _typed(entry, "metrics", dict, where),
                   _typed(entry, "config", dict, where))  # fmt: skip


@dataclass(frozen=True)
class ShapeSection:
    """The manifest's ``shape`` entry: the shape model kinds trained and the one chosen.

    Attributes:
        file: The chosen model's file (:data:`SHAPE_MODEL_FILE`).
        chosen: The kind kept as ``file`` (None when not recorded).
        outputs: The model outputs, in order (None when not recorded).
        selection: How ``chosen`` was chosen, for people (None when not recorded).
        kinds: Each kind trained, by name (None when not recorded).
    """

    file: str
    chosen: str | None = None
    outputs: tuple[str, ...] | None = None
    selection: str | None = None
    kinds: Mapping[str, ModelEntry] | None = None

    def to_json(self) -> dict[str, object]:
        """Return the entry as written (absent fields left out)."""
        fields: dict[str, object | None] = {
            "outputs": list(self.outputs) if self.outputs is not None else None,
            "chosen": self.chosen,
            "selection": self.selection,
            "file": self.file,
            "kinds": (
                {k: e.to_json() for k, e in self.kinds.items()} if self.kinds is not None else None
            ),
        }
        return {k: v for k, v in fields.items() if v is not None}

    @classmethod
    def from_json(cls, data: object, where: str) -> ShapeSection:
        """Return the entry read from its JSON object.

        Raises:
            PerceptionError: On a missing ``file`` or a mistyped field (``WHEREFIELD: why``;
                ``where`` is the file and ``shape.``).
        """
        shape = _object(data, where)
        _check_keys(shape, ("outputs", "chosen", "selection", "file", "kinds"), where)
        outputs = _typed(shape, "outputs", list, where)
        if outputs is not None and not all(isinstance(o, str) for o in outputs):
            raise PerceptionError(f"{where}outputs: expected a list of names, got {outputs!r}")
        kinds = _typed(shape, "kinds", dict, where)
        return cls(
            file=_file_name(shape, where),
            chosen=_typed(shape, "chosen", str, where),
            outputs=tuple(outputs) if outputs is not None else None,
            selection=_typed(shape, "selection", str, where),
            kinds=(
                {k: ModelEntry.from_json(v, f"{where}kinds.{k}.") for k, v in kinds.items()}
                if kinds is not None
                else None
            ),
        )


_TOP = ("format", "config_name", "seed", "data_version", "data_generator", "data_fingerprint",
        "torch_version", "config", "dataset", "shape", "extra", "seconds")  # fmt: skip
"""The manifest's fields, in the order they are written."""


@dataclass(frozen=True)
class ModelManifest:
    """A model folder's ``manifest.json``.

    Attributes:
        shape: The shape models.
        extra: The other models (``material``), by name.
        format: :data:`MANIFEST_FORMAT`.
        config_name: The training config's name.
        seed: The training seed.
        data_version: Identity of the training data (generator and fingerprint prefix).
        data_generator: The shape data generator's version.
        data_fingerprint: The full fingerprint of the training data.
        torch_version: The torch that trained the models.
        config: The training config as written.
        dataset: Counts and variants of the training data as written.
        seconds: Wall-clock time of each training stage and ``total`` (s).

    Optional fields are None when absent and stay absent when written.
    """

    shape: ShapeSection
    extra: Mapping[str, ModelEntry] = field(default_factory=dict)
    format: str = MANIFEST_FORMAT
    config_name: str | None = None
    seed: int | None = None
    data_version: str | None = None
    data_generator: str | None = None
    data_fingerprint: str | None = None
    torch_version: str | None = None
    config: JsonObject | None = None
    dataset: JsonObject | None = None
    seconds: Mapping[str, float] | None = None

    def __post_init__(self) -> None:
        """Check the format.

        Raises:
            PerceptionError: On a format other than :data:`MANIFEST_FORMAT`.
        """
        if self.format != MANIFEST_FORMAT:
            raise PerceptionError(f"format: expected {MANIFEST_FORMAT!r}, got {self.format!r}")

    def to_json(self) -> dict[str, object]:
        """Return the manifest document (absent fields left out)."""
        values: dict[str, object | None] = {
            "format": self.format,
            "config_name": self.config_name,
            "seed": self.seed,
            "data_version": self.data_version,
            "data_generator": self.data_generator,
            "data_fingerprint": self.data_fingerprint,
            "torch_version": self.torch_version,
            "config": self.config,
            "dataset": self.dataset,
            "shape": self.shape.to_json(),
            "extra": {k: e.to_json() for k, e in self.extra.items()},
            "seconds": self.seconds,
        }
        return {k: v for k, v in values.items() if v is not None}

    @classmethod
    def from_json(cls, data: object, where: str) -> ModelManifest:
        """Return the manifest read from its parsed JSON.

        Raises:
            PerceptionError: On a bad format, a missing ``shape.file`` or a mistyped field,
                naming ``where`` and the field.
        """
        at = f"{where}: "
        top = _object(data, at)
        _check_keys(top, _TOP, at)
        if top.get("format") != MANIFEST_FORMAT:
            raise PerceptionError(f"{where}: format: expected {MANIFEST_FORMAT!r}")
        if "shape" not in top:
            raise PerceptionError(f"{where}: shape.file: expected a file name, got None")
        extra = _typed(top, "extra", dict, at) or {}
        seconds = _typed(top, "seconds", dict, at)
        strings = {k: _typed(top, k, str, at) for k in _TOP[1:7] if k != "seed"}
        return cls(
            shape=ShapeSection.from_json(top["shape"], f"{where}: shape."),
            extra={k: ModelEntry.from_json(v, f"{where}: extra.{k}.") for k, v in extra.items()},
            seed=_typed(top, "seed", int, at),
            config=_typed(top, "config", dict, at),
            dataset=_typed(top, "dataset", dict, at),
            seconds=seconds,
            **strings,
        )

    @property
    def chosen(self) -> str:
        """The shape model kind kept as :data:`SHAPE_MODEL_FILE` (``?`` when not recorded)."""
        return self.shape.chosen or "?"


@dataclass(frozen=True)
class ModelFolder:
    """A trained model folder, as its manifest describes it.

    Attributes:
        folder: The folder.
        manifest: The manifest.
        shape_file: The chosen shape model (exists).
        material_file: The material model (exists).
    """

    folder: Path
    manifest: ModelManifest
    shape_file: Path
    material_file: Path

    @property
    def chosen(self) -> str:
        """The shape model kind kept as :data:`SHAPE_MODEL_FILE` (``?`` when not recorded)."""
        return self.manifest.chosen


def has_models(folder: Path) -> bool:
    """Return whether ``folder`` holds a model manifest (trained models, maybe incomplete)."""
    return (folder / MANIFEST_FILE).is_file()


def write_manifest(folder: Path, manifest: ModelManifest) -> Path:
    """Write a model folder's manifest (indented JSON, keys in the manifest's order).

    Args:
        folder: The model folder (it exists; the model files are written first).
        manifest: The manifest.

    Returns:
        The manifest file.

    Raises:
        FileAccessError: The manifest cannot be written (a full disk keeps the previous one).
    """
    path = folder / MANIFEST_FILE
    write_atomic(path, json.dumps(manifest.to_json(), indent=2, sort_keys=False) + "\n")
    return path


def read_manifest(folder: Path) -> ModelManifest:
    """Read a model folder's manifest.

    Raises:
        PerceptionError: No manifest, not JSON, or a bad field (the file and field are named).
    """
    path = folder / MANIFEST_FILE
    if not path.is_file():
        raise PerceptionError(f"{folder}: no {MANIFEST_FILE} of trained perception models")
    try:
        document = json.loads(read_text(path))
    except FileAccessError as exc:
        raise PerceptionError(str(exc)) from None
    except (ValueError, RecursionError) as exc:
        raise PerceptionError(f"{path}: not a readable JSON manifest: {exc}") from None
    return ModelManifest.from_json(document, str(path))


def read_model_folder(folder: Path) -> ModelFolder:
    """Read a model folder's manifest and find the shape and material model files it names.

    Raises:
        PerceptionError: No or bad manifest, a missing ``shape.file`` or ``extra.material.file``,
            or a named file that is missing.
    """
    manifest = read_manifest(folder)
    path = folder / MANIFEST_FILE
    material = manifest.extra.get("material")
    if material is None:
        raise PerceptionError(f"{path}: extra.material.file: expected a file name, got None")
    shape_file, material_file = folder / manifest.shape.file, folder / material.file
    for model in (shape_file, material_file):
        if not model.is_file():
            raise PerceptionError(f"{path}: names {model.name}, which is missing")
    return ModelFolder(folder, manifest, shape_file, material_file)
