"""The planner's own UTF-8 reader: a byte-order mark allowed, bad bytes named with their offset."""

from __future__ import annotations

from pathlib import Path

import pytest

from toolsmith.planner.errors import PlannerError
from toolsmith.planner.files import read_text


def test_bom_is_dropped(tmp_path: Path) -> None:
    path = tmp_path / "d.pddl"
    path.write_bytes(b"\xef\xbb\xbf(define)")
    assert read_text(path) == "(define)"


def test_bad_byte_is_named(tmp_path: Path) -> None:
    path = tmp_path / "d.pddl"
    path.write_bytes(b"(define \xe9)")
    with pytest.raises(PlannerError, match=r"d\.pddl: not UTF-8 text: byte 0xe9 at byte offset 8"):
        read_text(path)
