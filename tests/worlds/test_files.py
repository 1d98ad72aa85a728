"""Reading UTF-8 safely, writing atomically, refusing unwritable outputs before any work."""

from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest

from toolsmith.worlds import files
from toolsmith.worlds.errors import FileAccessError, ScenarioError


def test_read_text_drops_a_byte_order_mark(tmp_path: Path) -> None:
    path = tmp_path / "a.json"
    path.write_bytes(b"\xef\xbb\xbf{}")
    assert files.read_text(path) == "{}"


def test_read_text_names_the_file_and_byte_offset(tmp_path: Path) -> None:
    path = tmp_path / "a.json"
    path.write_bytes(b'{"name": "ok\xff"}')
    with pytest.raises(
        FileAccessError, match=r"a\.json: not UTF-8 text: byte 0xff at byte offset 12"
    ):
        files.read_text(path)


def test_the_offset_counts_the_byte_order_mark(tmp_path: Path) -> None:
    path = tmp_path / "a.json"
    path.write_bytes(b"\xef\xbb\xbfab\xc3")
    with pytest.raises(FileAccessError, match="byte 0xc3 at byte offset 5"):
        files.read_text(path)


def test_read_text_of_a_missing_file_is_one_error(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="cannot read: no such file"):
        files.read_text(tmp_path / "missing.json")


def test_write_atomic_writes_text_with_the_umask_mode(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "out.json"
    files.write_atomic(path, "héllo\n")
    assert path.read_text(encoding="utf-8") == "héllo\n"
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask
    assert [p.name for p in path.parent.iterdir()] == ["out.json"]


def test_a_full_disk_keeps_the_previous_file_and_no_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "out.csv"
    path.write_text("previous\n", encoding="utf-8")

    def full(fd: int, data: memoryview) -> int:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(files.os, "write", full)
    with pytest.raises(FileAccessError, match=r"cannot write .*out\.csv: the disk is full.*kept"):
        files.write_atomic(path, "new\n")
    assert path.read_text(encoding="utf-8") == "previous\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.csv"]


def test_an_interrupt_mid_write_removes_the_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def interrupted(fd: int) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(files.os, "fsync", interrupted)
    with pytest.raises(KeyboardInterrupt):
        files.write_atomic(tmp_path / "out.json", "{}")
    assert list(tmp_path.iterdir()) == []


def test_write_atomic_over_a_folder_is_one_error(tmp_path: Path) -> None:
    (tmp_path / "out.json").mkdir()
    with pytest.raises(FileAccessError, match=r"cannot write .*out\.json: it is a folder"):
        files.write_atomic(tmp_path / "out.json", "{}")
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]


def test_check_output_file_refuses_a_folder(tmp_path: Path) -> None:
    with pytest.raises(FileAccessError, match=r"--out .*: is a folder; expected a file name"):
        files.check_output_file(tmp_path)


def test_check_output_file_refuses_a_path_under_a_file(tmp_path: Path) -> None:
    (tmp_path / "plain").write_text("x", encoding="utf-8")
    with pytest.raises(FileAccessError, match=r"--trace .*: .*plain is a file, not a folder"):
        files.check_output_file(tmp_path / "plain" / "deeper" / "out.json", option="--trace")


def test_check_output_folder_refuses_a_file(tmp_path: Path) -> None:
    (tmp_path / "plain").write_text("x", encoding="utf-8")
    with pytest.raises(FileAccessError, match="is a file; expected a folder"):
        files.check_output_folder(tmp_path / "plain")


def test_check_output_refuses_an_unwritable_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def read_only(*args: object, **kwargs: object) -> None:
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(files.tempfile, "TemporaryFile", read_only)
    with pytest.raises(
        FileAccessError, match=r"cannot write into .*: the file system is read-only"
    ):
        files.check_output_folder(tmp_path / "new" / "suite")


def test_check_output_accepts_new_paths_and_creates_nothing(tmp_path: Path) -> None:
    files.check_output_file(tmp_path / "a" / "b" / "out.json")
    files.check_output_folder(tmp_path / "c")
    assert list(tmp_path.iterdir()) == []


def test_a_link_is_followed_and_stays_a_link(tmp_path: Path) -> None:
    (tmp_path / "real").mkdir()
    target = tmp_path / "real" / "t.txt"
    target.write_text("old\n", encoding="utf-8")
    link = tmp_path / "link.txt"
    link.symlink_to(target)
    files.check_output_file(link)
    files.write_atomic(link, "new\n")
    assert link.is_symlink()
    assert target.read_text(encoding="utf-8") == "new\n"


def test_a_pipe_or_device_is_refused_not_replaced(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(FileAccessError, match="is not a regular file"):
        files.check_output_file(fifo)
    with pytest.raises(FileAccessError, match="is not a regular file"):
        files.write_atomic(fifo, "x")
    assert fifo.is_fifo()
    with pytest.raises(FileAccessError, match="is not a regular file"):
        files.check_output_file(Path("/dev/null"))


def test_a_replaced_file_keeps_its_mode(tmp_path: Path) -> None:
    path = tmp_path / "private.json"
    path.write_text("{}", encoding="utf-8")
    path.chmod(0o600)
    files.write_atomic(path, "{}\n")
    assert path.stat().st_mode & 0o777 == 0o600
