"""Tests of the verification and rejected-draws file owners."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.scene_records import (
    RejectedDraws,
    read_rejected,
    read_verification,
    write_rejected,
    write_verification,
)

SUITES = Path(__file__).resolve().parents[3] / "worlds" / "data" / "suites"
SHIPPED = sorted(SUITES.glob("*/*.verification.json"))


def test_there_are_shipped_verification_files() -> None:
    assert len(SHIPPED) >= 100


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_a_shipped_verification_file_reads_and_writes_back_byte_identically(
    path: Path, tmp_path: Path
) -> None:
    out = tmp_path / path.name
    write_verification(out, read_verification(path))
    assert out.read_bytes() == path.read_bytes()


def _shipped_document() -> dict[str, object]:
    data = json.loads(SHIPPED[0].read_text(encoding="utf-8"))
    assert isinstance(data, dict)
    return data


def test_a_corrupt_verification_file_gives_one_line_naming_the_file(tmp_path: Path) -> None:
    path = tmp_path / "x.verification.json"
    path.write_text("{not json", encoding="utf-8")
    with pytest.raises(ExecutiveError) as info:
        read_verification(path)
    message = str(info.value)
    assert message.startswith(f"{path}: not JSON") and "\n" not in message


def test_a_missing_verification_file_names_it(tmp_path: Path) -> None:
    with pytest.raises(ExecutiveError, match="cannot read"):
        read_verification(tmp_path / "absent.verification.json")


@pytest.mark.parametrize("field", ["pairs", "designated", "accepted", "scenario"])
def test_a_missing_field_names_the_file_and_field(field: str, tmp_path: Path) -> None:
    document = _shipped_document()
    del document[field]
    path = tmp_path / "x.verification.json"
    path.write_text(json.dumps(document), encoding="utf-8")
    with pytest.raises(ExecutiveError) as info:
        read_verification(path)
    assert str(info.value) == f"{path}: {field}: missing required field"


def test_a_bad_pair_names_its_index_and_field(tmp_path: Path) -> None:
    document = _shipped_document()
    pairs = document["pairs"]
    assert isinstance(pairs, list)
    pairs[0]["outcome"] = "exploded"
    del pairs[1]["handle"]
    path = tmp_path / "x.verification.json"
    path.write_text(json.dumps(document), encoding="utf-8")
    with pytest.raises(ExecutiveError, match=r"pairs\[0\]: outcome: expected one of"):
        read_verification(path)
    pairs[0]["outcome"] = "success"
    path.write_text(json.dumps(document), encoding="utf-8")
    with pytest.raises(ExecutiveError, match=r"pairs\[1\]: handle: missing required field"):
        read_verification(path)


def test_rejected_draws_round_trip(tmp_path: Path) -> None:
    record = RejectedDraws("rake-07", ("attempt 0: no", "attempt 1: no"), ("disc", "pizza"))
    path = tmp_path / "rake-07.rejected.json"
    write_rejected(path, record)
    assert read_rejected(path) == record
    assert json.loads(path.read_text(encoding="utf-8")) == {
        "scenario": "rake-07",
        "rejections": ["attempt 0: no", "attempt 1: no"],
        "excluded": ["disc", "pizza"],
    }


def test_a_rejected_file_without_rejections_names_the_field(tmp_path: Path) -> None:
    path = tmp_path / "rake-07.rejected.json"
    path.write_text(json.dumps({"scenario": "rake-07", "excluded": []}), encoding="utf-8")
    with pytest.raises(ExecutiveError) as info:
        read_rejected(path)
    assert str(info.value) == f"{path}: rejections: missing required field"
    path.write_text("[", encoding="utf-8")
    with pytest.raises(ExecutiveError, match="not JSON"):
        read_rejected(path)
