"""Tests of the perception model folder: the manifest written and read, and its errors."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.model_folder import (
    DEFAULT_MODELS_DIR,
    MANIFEST_FILE,
    MANIFEST_FORMAT,
    MATERIAL_MODEL_FILE,
    SHAPE_MODEL_FILE,
    has_models,
    read_manifest,
    read_model_folder,
    shape_kind_file,
    write_manifest,
)


def _manifest() -> dict[str, object]:
    return {
        "format": MANIFEST_FORMAT,
        "seed": 3,
        "shape": {"chosen": "pointnet", "file": SHAPE_MODEL_FILE},
        "extra": {"material": {"file": MATERIAL_MODEL_FILE, "metrics": {"accuracy": 0.9}}},
    }


def _folder(tmp_path: Path) -> Path:
    for name in (SHAPE_MODEL_FILE, MATERIAL_MODEL_FILE):
        (tmp_path / name).write_bytes(b"model")
    return tmp_path


def test_a_written_manifest_reads_back_with_its_model_files(tmp_path: Path) -> None:
    folder = _folder(tmp_path)
    assert not has_models(folder)
    path = write_manifest(folder, _manifest())
    assert path == folder / MANIFEST_FILE and has_models(folder)
    assert path.read_text() == json.dumps(_manifest(), indent=2) + "\n"
    models = read_model_folder(folder)
    assert models.manifest == _manifest() and models.chosen == "pointnet"
    assert models.shape_file == folder / SHAPE_MODEL_FILE
    assert models.material_file == folder / MATERIAL_MODEL_FILE
    assert shape_kind_file("esf_mlp") == "shape_model_esf_mlp.pt"


def test_the_shipped_models_folder_reads() -> None:
    models = read_model_folder(DEFAULT_MODELS_DIR)
    assert models.manifest["format"] == MANIFEST_FORMAT
    assert models.shape_file.name == SHAPE_MODEL_FILE and models.material_file.is_file()


def test_the_writer_refuses_a_manifest_without_format_or_shape_file(tmp_path: Path) -> None:
    with pytest.raises(PerceptionError, match="format: expected 'toolsmith-perception-manifest/1'"):
        write_manifest(tmp_path, {**_manifest(), "format": "other"})
    with pytest.raises(PerceptionError, match=r"shape\.file: expected a file name, got None"):
        write_manifest(tmp_path, {**_manifest(), "shape": {"chosen": "pointnet"}})
    assert not has_models(tmp_path)


def test_a_folder_without_a_manifest_says_so(tmp_path: Path) -> None:
    with pytest.raises(PerceptionError, match=re.escape(f"{tmp_path}: no manifest.json of")):
        read_model_folder(tmp_path)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("{", "not a readable JSON manifest"),
        ("[]", "expected an object, got list"),
        (json.dumps({**_manifest(), "extra": {}}), "extra.material.file: expected a file name"),
        (json.dumps({**_manifest(), "shape": {"file": 3}}), "shape.file: expected a file name"),
    ],
)
def test_a_bad_manifest_names_the_file_and_field(tmp_path: Path, text: str, message: str) -> None:
    (_folder(tmp_path) / MANIFEST_FILE).write_text(text)
    with pytest.raises(PerceptionError, match=re.escape(f"{tmp_path / MANIFEST_FILE}: {message}")):
        read_model_folder(tmp_path)


def test_a_named_model_file_that_is_missing_is_named(tmp_path: Path) -> None:
    write_manifest(_folder(tmp_path), _manifest())
    (tmp_path / MATERIAL_MODEL_FILE).unlink()
    assert read_manifest(tmp_path)["seed"] == 3
    with pytest.raises(PerceptionError, match=f"names {MATERIAL_MODEL_FILE}, which is missing"):
        read_model_folder(tmp_path)
