"""Results and suite JSON files: written whole through worlds.files, never half-written."""

from __future__ import annotations

import errno
import json
from pathlib import Path

import pytest

from toolsmith.executive.lab.json_files import write_json_atomic
from toolsmith.worlds import files as files_module
from toolsmith.worlds.errors import FileAccessError


def _full_disk(*args: object) -> int:
    raise OSError(errno.ENOSPC, "No space left on device")


def test_writes_indented_json_and_creates_the_folder(tmp_path: Path) -> None:
    path = tmp_path / "results" / "sim.json"
    write_json_atomic(path, {"complete": True, "cases": [1, 2], "where": Path("/x")})
    assert json.loads(path.read_text(encoding="utf-8")) == {
        "complete": True,
        "cases": [1, 2],
        "where": "/x",
    }
    assert path.read_text(encoding="utf-8").endswith("\n}\n")
    assert [p.name for p in path.parent.iterdir()] == ["sim.json"]


def test_a_full_disk_keeps_the_previous_results_and_leaves_no_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "results.json"
    write_json_atomic(path, {"complete": False, "cases": [1]})
    before = path.read_bytes()
    monkeypatch.setattr(files_module.os, "write", _full_disk)
    with pytest.raises(FileAccessError) as info:
        write_json_atomic(path, {"complete": True, "cases": [1, 2]})
    assert str(info.value) == (
        f"cannot write {path}: the disk is full (no space left on the device); "
        "the previous file is kept"
    )
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["results.json"]


def test_a_folder_in_the_way_is_one_error_and_stays_a_folder(tmp_path: Path) -> None:
    path = tmp_path / "out.json"
    path.mkdir()
    with pytest.raises(FileAccessError, match=r"cannot write .*out\.json: it is a folder"):
        write_json_atomic(path, {"cases": []})
    assert path.is_dir() and list(path.iterdir()) == []
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]
