"""Tests of the verification and rejected-draws file owners."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest

from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.scene_records import (
    RejectedDraws,
    VerificationFile,
    read_rejected,
    read_verification,
    write_rejected,
    write_verification,
)
from toolsmith.executive.lab.scene_verification import PairOutcome, PairTruth, SceneVerification
from toolsmith.planner.construction import Outcome
from toolsmith.worlds.scenario import Construction

SUITES = Path(__file__).resolve().parents[3] / "worlds" / "data" / "suites"
BUILT = sorted(SUITES.glob("*/*.verification.json"))
"""The open-world suites' verification files (every pair's trials over the copies)."""
SHIPPED = sorted((SUITES / "retired").glob("*/*.verification.json"))
"""The retired fixed-pair suites' files (each pair tried once, in the scene itself)."""


def test_there_are_shipped_verification_files() -> None:
    assert len(SHIPPED) >= 100
    assert len(BUILT) >= 100


@pytest.mark.parametrize("path", BUILT, ids=lambda p: p.name)
def test_a_built_suites_file_is_written_back_as_it_was_read(path: Path) -> None:
    raw = _raw(path)
    record = read_verification(path)
    assert record.to_json() == raw
    assert record.verification.copies and record.verification.accepted == raw["accepted"]
    for pair in record.verification.pairs:
        assert [t.copy for t in pair.trials] == sorted(t.copy for t in pair.trials)


def _raw(path: Path) -> dict[str, Any]:
    data = json.loads(path.read_text(encoding="utf-8"))
    assert isinstance(data, dict)
    return data


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_a_retired_suites_file_reads_each_pair_as_one_trial_in_the_scene_itself(
    path: Path,
) -> None:
    raw = _raw(path)
    record = read_verification(path)
    verification = record.verification
    assert verification.scenario == raw["scenario"]
    assert verification.copies == ()
    assert len(verification.pairs) == len(raw["pairs"])
    for pair, stored in zip(verification.pairs, raw["pairs"], strict=True):
        assert pair.construction == Construction(
            stored["action_part"], stored["handle"], stored["tool"]
        )
        (trial,) = pair.trials
        assert trial.copy == 0
        assert trial.outcome == stored["outcome"]
        assert (trial.join_reason, trial.use_reason) == (stored["join_reason"],
                                                        stored["use_reason"])  # fmt: skip
        assert trial.measured == stored["measured"]
        assert pair.works == (stored["outcome"] == "success")
    designated = raw["designated"]
    construction = Construction(designated["action_part"], designated["handle"],
                                designated["tool"])  # fmt: skip
    assert raw["accepted"] and verification.accepted
    # The retired suites accepted a scene when only its designated pair worked: it is the truth.
    assert [p.construction for p in verification.working] == [construction]
    assert verification.working[0].success_rate == 1.0
    assert record.attempt == raw.get("attempt")
    assert (record.faults is not None) == ("faults" in raw)


def test_a_retired_file_whose_pairs_name_no_tool_takes_the_designated_ones(
    tmp_path: Path,
) -> None:
    """Files written before adaptability suites name the tool only in ``designated``."""
    document = _raw(SUITES / "retired" / "paper-sim" / "paper-sim-hit-00.verification.json")
    for pair in document["pairs"]:
        del pair["tool"]
    path = tmp_path / "old.verification.json"
    path.write_text(json.dumps(document), encoding="utf-8")
    pairs = read_verification(path).verification.pairs
    assert {p.construction.tool for p in pairs} == {"hit"}


def _trial(part: str, handle: str, outcome: str, copy: int, **kwargs: Any) -> PairOutcome:
    use = None if outcome == "attach_failed" else kwargs.pop("use_reason", "nail_depth_mm 6.1")
    join = kwargs.pop("join", "held")
    measured = kwargs.pop("measured", {"join.strength_n": 40.0})
    return PairOutcome(part, handle, "magnetic", Outcome(outcome), "hit", join, use, measured,
                       0.812, 9.062, copy)  # fmt: skip


def _new_format() -> VerificationFile:
    """A verification of a drawn scene: one pair works in 2 of 3 copies, one never joins."""
    works = PairTruth(
        Construction("metal_square", "wood_long_endPoint", "hit"),
        (
            _trial("metal_square", "wood_long_endPoint", "success", 0),
            _trial("metal_square", "wood_long_endPoint", "use_failed", 1,
                   use_reason="nail_depth_mm 4.2 (needs nail_depth_mm >= 5): failure"),
            _trial("metal_square", "wood_long_endPoint", "success", 2,
                   measured={"join.strength_n": 40.0, "use.nail_depth_mm": 6.25}),
        ),
    )  # fmt: skip
    fails = PairTruth(
        Construction("wood_long_endPoint", "metal_square", "hit"),
        tuple(_trial("wood_long_endPoint", "metal_square", "attach_failed", k,
                     join="cannot descend onto metal_square: line collides near (0.5, 0.2, 0.6) m")
              for k in range(3)),
    )  # fmt: skip
    copies = tuple(f"tiny-00.copy{k}.json" for k in range(3))
    verification = SceneVerification("tiny-00", copies, (fails, works), True, "1 of 2 work", 7.5)
    return VerificationFile(verification, None, 2, 31.25)


def test_a_new_format_file_round_trips_byte_identically(tmp_path: Path) -> None:
    record = _new_format()
    first, second = tmp_path / "a.verification.json", tmp_path / "b.verification.json"
    write_verification(first, record)
    read = read_verification(first)
    assert read == record
    write_verification(second, read)
    assert second.read_bytes() == first.read_bytes()
    document = json.loads(first.read_text(encoding="utf-8"))
    assert list(document) == ["scenario", "copies", "works_min", "accepted", "reason", "seconds",
                              "pairs", "attempt", "scene_seconds"]  # fmt: skip
    assert document["works_min"] == 2
    assert [p["works"] for p in document["pairs"]] == [False, True]
    assert document["pairs"][1]["success_rate"] == pytest.approx(0.6667)
    causes = [[t["cause"] for t in p["trials"]] for p in document["pairs"]]
    assert causes == [["reach", "reach", "reach"], [None, "use_short", None]]
    assert [t["copy"] for t in document["pairs"][1]["trials"]] == [0, 1, 2]
    assert [p.construction.handle for p in read.verification.working] == ["wood_long_endPoint"]


def test_a_faulted_scenes_record_round_trips(tmp_path: Path) -> None:
    faults = {"source_scene": "tiny-00", "accepted": True, "injected": {"spectra": {}}}
    record = VerificationFile(_new_format().verification, faults=faults)
    path = tmp_path / "f.verification.json"
    write_verification(path, record)
    assert read_verification(path).faults == faults
    assert json.loads(path.read_text(encoding="utf-8"))["faults"] == faults


def _write(document: dict[str, Any], tmp_path: Path) -> Path:
    path = tmp_path / "x.verification.json"
    path.write_text(json.dumps(document), encoding="utf-8")
    return path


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


@pytest.mark.parametrize("field", ["pairs", "copies", "accepted", "scenario", "reason"])
def test_a_missing_field_names_the_file_and_field(field: str, tmp_path: Path) -> None:
    document = _new_format().to_json()
    del document[field]
    path = _write(document, tmp_path)
    with pytest.raises(ExecutiveError) as info:
        read_verification(path)
    assert str(info.value) == f"{path}: {field}: missing required field"


@pytest.mark.parametrize("field", ["pairs", "accepted", "scenario"])
def test_a_retired_file_missing_a_field_names_it(field: str, tmp_path: Path) -> None:
    document = _raw(SHIPPED[0])
    del document[field]
    path = _write(document, tmp_path)
    with pytest.raises(ExecutiveError) as info:
        read_verification(path)
    assert str(info.value) == f"{path}: {field}: missing required field"


def test_a_bad_trial_names_its_pair_trial_and_field(tmp_path: Path) -> None:
    document = _new_format().to_json()
    good = copy.deepcopy(document)
    document["pairs"][0]["trials"][1]["outcome"] = "exploded"
    path = _write(document, tmp_path)
    with pytest.raises(ExecutiveError, match=r"pairs\[0\]: trials\[1\]: outcome: expected one of"):
        read_verification(path)
    document = copy.deepcopy(good)
    del document["pairs"][1]["handle"]
    with pytest.raises(ExecutiveError, match=r"pairs\[1\]: handle: missing required field"):
        read_verification(_write(document, tmp_path))
    document = copy.deepcopy(good)
    document["pairs"][1]["trials"][2]["copy"] = -1
    with pytest.raises(ExecutiveError, match=r"trials\[2\]: copy: expected an integer >= 0"):
        read_verification(_write(document, tmp_path))
    document = copy.deepcopy(good)
    document["pairs"][1]["trials"][0]["measured"] = {"use.nail_depth_mm": "deep"}
    with pytest.raises(ExecutiveError, match=r"trials\[0\]: measured: expected an object"):
        read_verification(_write(document, tmp_path))
    document = copy.deepcopy(good)
    document["copies"] = "tiny-00.copy0.json"
    with pytest.raises(ExecutiveError, match="copies: expected a list of strings"):
        read_verification(_write(document, tmp_path))
    document = copy.deepcopy(good)
    document["attempt"] = 1.5
    with pytest.raises(ExecutiveError, match=r"attempt: expected an integer, got 1\.5"):
        read_verification(_write(document, tmp_path))


def test_a_bad_pair_of_a_retired_file_names_its_index_and_field(tmp_path: Path) -> None:
    document = _raw(SHIPPED[0])
    pairs = document["pairs"]
    pairs[0]["outcome"] = "exploded"
    del pairs[1]["handle"]
    path = _write(document, tmp_path)
    with pytest.raises(ExecutiveError, match=r"pairs\[0\]: outcome: expected one of"):
        read_verification(path)
    pairs[0]["outcome"] = "success"
    path = _write(document, tmp_path)
    with pytest.raises(ExecutiveError, match=r"pairs\[1\]: handle: missing required field"):
        read_verification(path)
    document["designated"] = {"action_part": "metal_square"}
    with pytest.raises(ExecutiveError, match="designated: tool: missing required field"):
        read_verification(_write(document, tmp_path))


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
