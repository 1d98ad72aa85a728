"""Tests of the perception model folder: the manifest written and read, and its errors."""

from __future__ import annotations

import errno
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
    ModelEntry,
    ModelManifest,
    ShapeSection,
    has_models,
    read_manifest,
    read_model_folder,
    shape_kind_file,
    write_manifest,
)
from toolsmith.worlds import files as files_module
from toolsmith.worlds.errors import FileAccessError


def _manifest() -> dict[str, object]:
    return {
        "format": MANIFEST_FORMAT,
        "seed": 3,
        "shape": {"chosen": "pointnet", "file": SHAPE_MODEL_FILE},
        "extra": {"material": {"file": MATERIAL_MODEL_FILE, "metrics": {"accuracy": 0.9}}},
    }


def _typed() -> ModelManifest:
    return ModelManifest.from_json(_manifest(), "test")


def _folder(tmp_path: Path) -> Path:
    for name in (SHAPE_MODEL_FILE, MATERIAL_MODEL_FILE):
        (tmp_path / name).write_bytes(b"model")
    return tmp_path


def test_a_written_manifest_reads_back_with_its_model_files(tmp_path: Path) -> None:
    folder = _folder(tmp_path)
    assert not has_models(folder)
    path = write_manifest(folder, _typed())
    assert path == folder / MANIFEST_FILE and has_models(folder)
    assert path.read_text() == json.dumps(_manifest(), indent=2) + "\n"
    models = read_model_folder(folder)
    assert models.manifest.to_json() == _manifest() and models.chosen == "pointnet"
    assert models.manifest.extra["material"] == ModelEntry(MATERIAL_MODEL_FILE, {"accuracy": 0.9})
    assert models.shape_file == folder / SHAPE_MODEL_FILE
    assert models.material_file == folder / MATERIAL_MODEL_FILE
    assert shape_kind_file("esf_mlp") == "shape_model_esf_mlp.pt"


def test_a_manifest_on_a_full_disk_keeps_the_previous_one_and_leaves_no_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    folder = _folder(tmp_path)
    path = write_manifest(folder, _typed())
    before = path.read_bytes()

    def full_disk(*args: object) -> int:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(files_module.os, "write", full_disk)
    with pytest.raises(FileAccessError, match=r"manifest\.json: the disk is full.*kept"):
        write_manifest(folder, _typed())
    assert path.read_bytes() == before
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        [MANIFEST_FILE, SHAPE_MODEL_FILE, MATERIAL_MODEL_FILE]
    )


def test_the_shipped_models_folder_reads() -> None:
    models = read_model_folder(DEFAULT_MODELS_DIR)
    assert models.manifest.format == MANIFEST_FORMAT
    assert models.shape_file.name == SHAPE_MODEL_FILE and models.material_file.is_file()


def test_the_shipped_manifest_reads_and_writes_back_byte_identically(tmp_path: Path) -> None:
    write_manifest(tmp_path, read_manifest(DEFAULT_MODELS_DIR))
    shipped = (DEFAULT_MODELS_DIR / MANIFEST_FILE).read_bytes()
    assert (tmp_path / MANIFEST_FILE).read_bytes() == shipped


def test_a_typed_manifest_writes_its_fields_in_order() -> None:
    manifest = ModelManifest(
        ShapeSection(SHAPE_MODEL_FILE, chosen="esf_mlp", kinds={"esf_mlp": ModelEntry("a.pt")}),
        extra={"material": ModelEntry(MATERIAL_MODEL_FILE, config={"hidden": [4]})},
        seed=1,
    )
    assert list(manifest.to_json()) == ["format", "seed", "shape", "extra"]
    assert manifest.to_json()["shape"] == {
        "chosen": "esf_mlp", "file": SHAPE_MODEL_FILE, "kinds": {"esf_mlp": {"file": "a.pt"}}
    }  # fmt: skip
    assert ModelManifest.from_json(manifest.to_json(), "x") == manifest


def test_a_manifest_without_format_or_shape_file_is_refused(tmp_path: Path) -> None:
    with pytest.raises(
        PerceptionError, match="x: format: expected 'toolsmith-perception-manifest/1'"
    ):
        ModelManifest.from_json({**_manifest(), "format": "other"}, "x")
    with pytest.raises(PerceptionError, match=r"x: shape\.file: expected a file name, got None"):
        ModelManifest.from_json({**_manifest(), "shape": {"chosen": "pointnet"}}, "x")
    with pytest.raises(PerceptionError, match="format: expected"):
        ModelManifest(ShapeSection(SHAPE_MODEL_FILE), format="other")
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
        (json.dumps({**_manifest(), "seed": "3"}), "seed: expected an integer, got '3'"),
        (
            json.dumps({**_manifest(), "shape": {"file": "s.pt", "kinds": {"pointnet": {}}}}),
            "shape.kinds.pointnet.file: expected a file name",
        ),
        (json.dumps({**_manifest(), "colour": 1}), "colour: unknown field"),
    ],
)
def test_a_bad_manifest_names_the_file_and_field(tmp_path: Path, text: str, message: str) -> None:
    (_folder(tmp_path) / MANIFEST_FILE).write_text(text)
    with pytest.raises(PerceptionError, match=re.escape(f"{tmp_path / MANIFEST_FILE}: {message}")):
        read_model_folder(tmp_path)


def test_a_named_model_file_that_is_missing_is_named(tmp_path: Path) -> None:
    write_manifest(_folder(tmp_path), _typed())
    (tmp_path / MATERIAL_MODEL_FILE).unlink()
    assert read_manifest(tmp_path).seed == 3
    with pytest.raises(PerceptionError, match=f"names {MATERIAL_MODEL_FILE}, which is missing"):
        read_model_folder(tmp_path)
