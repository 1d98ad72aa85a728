"""The perception model folder: its file layout and ``manifest.json``, written and read here.

A model folder holds ``shape_model.pt`` (the chosen shape model), ``shape_model_<kind>.pt`` (each
kind trained), ``material_model.pt`` and ``manifest.json``, written by
:func:`toolsmith.perception.training.train_perception` through :func:`write_manifest`. The
manifest names the model files (``shape.file``, ``extra.<name>.file``); readers find the files
through it (:func:`read_model_folder`), never by guessing names.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from toolsmith.perception.errors import PerceptionError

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


@dataclass(frozen=True)
class ModelFolder:
    """A trained model folder, as its manifest describes it.

    Attributes:
        folder: The folder.
        manifest: The manifest document, as written.
        shape_file: The chosen shape model (exists).
        material_file: The material model (exists).
    """

    folder: Path
    manifest: Mapping[str, object]
    shape_file: Path
    material_file: Path

    @property
    def chosen(self) -> str:
        """The shape model kind kept as :data:`SHAPE_MODEL_FILE` (``?`` when not recorded)."""
        shape = self.manifest.get("shape")
        return str(shape.get("chosen", "?")) if isinstance(shape, Mapping) else "?"


def has_models(folder: Path) -> bool:
    """Return whether ``folder`` holds a model manifest (trained models, maybe incomplete)."""
    return (folder / MANIFEST_FILE).is_file()


def write_manifest(folder: Path, manifest: Mapping[str, object]) -> Path:
    """Write a model folder's manifest (indented JSON, keys in the given order).

    Args:
        folder: The model folder (it exists; the model files are written first).
        manifest: The document; it must carry :data:`MANIFEST_FORMAT` and ``shape.file``.

    Returns:
        The manifest file.

    Raises:
        PerceptionError: A document without the format or the shape model's file.
    """
    path = folder / MANIFEST_FILE
    if manifest.get("format") != MANIFEST_FORMAT:
        raise PerceptionError(f"{path}: format: expected {MANIFEST_FORMAT!r}")
    _file_field(manifest, ("shape", "file"), path)
    path.write_text(json.dumps(manifest, indent=2, sort_keys=False) + "\n")
    return path


def read_manifest(folder: Path) -> Mapping[str, object]:
    """Read a model folder's manifest document.

    Raises:
        PerceptionError: No manifest, not JSON or not an object (the file is named).
    """
    path = folder / MANIFEST_FILE
    if not path.is_file():
        raise PerceptionError(f"{folder}: no {MANIFEST_FILE} of trained perception models")
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise PerceptionError(f"{path}: not a readable JSON manifest: {exc}") from None
    if not isinstance(document, dict):
        raise PerceptionError(f"{path}: expected an object, got {type(document).__name__}")
    return document


def read_model_folder(folder: Path) -> ModelFolder:
    """Read a model folder's manifest and find the shape and material model files it names.

    Raises:
        PerceptionError: No or bad manifest, a missing ``shape.file`` or ``extra.material.file``,
            or a named file that is missing.
    """
    manifest = read_manifest(folder)
    path = folder / MANIFEST_FILE
    shape_file = folder / _file_field(manifest, ("shape", "file"), path)
    material_file = folder / _file_field(manifest, ("extra", "material", "file"), path)
    for model in (shape_file, material_file):
        if not model.is_file():
            raise PerceptionError(f"{path}: names {model.name}, which is missing")
    return ModelFolder(folder, manifest, shape_file, material_file)


def _file_field(manifest: Mapping[str, object], keys: tuple[str, ...], path: Path) -> str:
    """Return the file name at ``keys`` (``shape.file``) of a manifest."""
    value: object = manifest
    for key in keys:
        value = value.get(key) if isinstance(value, Mapping) else None
    if not isinstance(value, str) or not value:
        dotted = ".".join(keys)
        raise PerceptionError(f"{path}: {dotted}: expected a file name, got {value!r}")
    return value
