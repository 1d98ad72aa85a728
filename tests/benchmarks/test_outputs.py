"""The benchmarks' results files: --out refused before the run, written whole, one-line errors."""

from __future__ import annotations

import argparse
import errno
import json
from pathlib import Path

import pytest

from benchmarks import skills_sim
from benchmarks.outputs import check_out, write_json
from toolsmith.worlds import files as files_module


def _parser() -> argparse.ArgumentParser:
    return argparse.ArgumentParser(prog="bench")


def test_a_folder_as_out_is_a_usage_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as stopped:
        check_out(_parser(), tmp_path)
    assert stopped.value.code == 2
    err = capsys.readouterr().err
    assert err.endswith(f"bench: error: --out {tmp_path}: is a folder; expected a file name\n")


def test_a_file_as_a_folder_is_a_usage_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plain = tmp_path / "models"
    plain.write_text("x")
    with pytest.raises(SystemExit) as stopped:
        check_out(_parser(), plain, "--models", folder=True)
    assert stopped.value.code == 2
    assert f"--models {plain}: is a file; expected a folder" in capsys.readouterr().err


def test_a_benchmark_refuses_its_out_before_it_runs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("the benchmark ran before --out was checked")

    monkeypatch.setattr(skills_sim, "_median_run", refuse)
    with pytest.raises(SystemExit) as stopped:
        skills_sim.main(["--out", str(tmp_path)])
    assert stopped.value.code == 2
    assert "is a folder; expected a file name" in capsys.readouterr().err


def test_a_full_disk_is_one_line_and_keeps_the_previous_results(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "r.json"
    write_json(path, {"run": 1})
    before = path.read_text()

    def full_disk(*args: object) -> int:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(files_module.os, "write", full_disk)
    with pytest.raises(SystemExit) as stopped:
        write_json(path, {"run": 2})
    assert str(stopped.value.code).startswith(f"error: cannot write {path}: the disk is full")
    assert "\n" not in str(stopped.value.code)
    assert path.read_text() == before and json.loads(before) == {"run": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]
