"""Tests of worlds.json_reader: JSON files decoded as UTF-8, a bad byte named by its offset."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from toolsmith.worlds.errors import FileAccessError, ScenarioError
from toolsmith.worlds.json_reader import read_json
from toolsmith.worlds.scenario import SCENARIO_DIR, load_scenario


def test_a_bad_byte_names_the_file_and_byte_offset(tmp_path: Path) -> None:
    path = tmp_path / "scene.json"
    path.write_bytes(b'{"name": "caf\xe9"}')
    with pytest.raises(
        FileAccessError, match=r"^scene\.json: not UTF-8 text: byte 0xe9 at byte offset 13 "
    ):
        read_json(path)


def test_a_byte_order_mark_is_accepted(tmp_path: Path) -> None:
    path = tmp_path / "scene.json"
    path.write_bytes(b'\xef\xbb\xbf{"name": "caf\xc3\xa9"}')
    assert read_json(path) == {"name": "café"}


def test_a_scenario_with_a_bad_byte_is_one_scenario_error(tmp_path: Path) -> None:
    shipped = sorted(SCENARIO_DIR.glob("*.json"))[0].read_bytes()
    at = shipped.index(b'"name"') + 1
    path = tmp_path / "broken.json"
    path.write_bytes(shipped[:at] + b"\xff" + shipped[at:])
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert str(caught.value).startswith(
        f"broken.json: not UTF-8 text: byte 0xff at byte offset {at}"
    )
    assert "\n" not in str(caught.value)


def test_invalid_json_still_names_line_and_column(tmp_path: Path) -> None:
    path = tmp_path / "scene.json"
    path.write_text('{\n  "name": ,\n}', encoding="utf-8")
    with pytest.raises(ScenarioError, match=re.escape("scene.json:2:11: invalid JSON")):
        read_json(path)
