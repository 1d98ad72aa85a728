"""Tests of the suite manifest: shipped ones round-trip byte for byte, bad ones fail clearly."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.suite_manifest import SceneEntry, SuiteManifest, read_suite_folder
from toolsmith.worlds.scenario import DATA, Construction, SensorFaults

SUITES = DATA / "suites"


SHIPPED = ["paper-sim", "adapt-sim", "faults-sim"]
RETIRED = [f"retired/{name}" for name in SHIPPED]


@pytest.mark.parametrize("suite", SHIPPED + RETIRED)
def test_a_shipped_manifest_is_written_back_byte_for_byte(suite: str, tmp_path: Path) -> None:
    source = SUITES / suite / "manifest.json"
    manifest = SuiteManifest.read(source)
    assert manifest.suite == suite.removeprefix("retired/")
    assert manifest.accepted == manifest.accepted_count > 0
    manifest.write(tmp_path / "manifest.json")
    assert (tmp_path / "manifest.json").read_bytes() == source.read_bytes()


def test_the_shipped_entries_are_typed() -> None:
    faults = SuiteManifest.read(SUITES / "faults-sim" / "manifest.json")
    paper = SuiteManifest.read(SUITES / "paper-sim" / "manifest.json")
    sources = {e.scenario: e for e in paper.scenes}
    for entry in faults.scenes:
        assert entry.source_scenario is not None and isinstance(entry.faults, SensorFaults)
        source = sources[entry.source_scenario]
        assert entry.scenario == entry.source_scenario.replace("paper-sim", "faults-sim", 1)
        assert entry.working_pairs == source.working_pairs and entry.objects == source.objects
        if entry.accepted:
            assert entry.faults.undeclared_magnets or entry.faults.spectra
        else:
            assert str(entry.reason).startswith("no fault rejects")
    adapt = SuiteManifest.read(SUITES / "adapt-sim" / "manifest.json")
    assert adapt.tools == ("fasten", "cook", "clean")
    first = adapt.scenes[0]
    # An adaptability scene is named by its task; its working pairs say which tools work.
    assert first.tool == first.task == "fasten"
    assert first.working_pairs and {p.tool for p in first.working_pairs} <= {"hit", "screw"}


def test_the_retired_entries_are_typed() -> None:
    faults = SuiteManifest.read(SUITES / "retired" / "faults-sim" / "manifest.json")
    first = faults.scenes[0]
    assert first.source_scenario == "paper-sim-hit-00" and first.candidates_tried == 1
    assert first.faults == SensorFaults(undeclared_magnets=("wood_long_endPoint",))
    assert first.truth == Construction("metal_square", "wood_long_endPoint", "hit")
    adapt = SuiteManifest.read(SUITES / "retired" / "adapt-sim" / "manifest.json")
    assert adapt.tools == ("fasten", "cook", "clean")
    assert adapt.scenes[0].task == "fasten" and adapt.scenes[0].tool == "screw"


def _entry(**fields: object) -> dict[str, object]:
    return {"scenario": "s-00", "tool": "hit", "file": "s-00.json", "accepted": True, **fields}


def _check(tmp_path: Path, document: object, message: str) -> None:
    path = tmp_path / "manifest.json"
    path.write_text(json.dumps(document), encoding="utf-8")
    with pytest.raises(ExecutiveError, match=re.escape(f"{path}: {message}")) as info:
        SuiteManifest.read(path)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("document", "message"),
    [
        ([], "expected an object, got []"),
        ({"suite": "s"}, "scenes: expected a list, got None"),
        ({"scenes": [], "sede": 0}, "sede: unknown field (allowed: accepted, objects,"),
        ({"scenes": [], "seed": "0"}, "seed: expected an integer, got '0'"),
        ({"scenes": [], "tools": ["hit", 3]}, "tools: expected a list of strings"),
        ({"scenes": [7]}, "scenes[0]: expected an object, got 7"),
        ({"scenes": [_entry(scenario="")]}, "scenes[0].scenario: expected a non-empty string"),
        ({"scenes": [{"tool": "hit"}]}, "scenes[0].scenario: missing required field"),
        ({"scenes": [_entry(accepted="yes")]}, "scenes[0].accepted: expected true or false"),
        ({"scenes": [_entry(attempts=1.5)]}, "scenes[0].attempts: expected an integer, got 1.5"),
        ({"scenes": [_entry(attempts=-1)]}, "scenes[0].attempts: expected >= 0, got -1"),
        ({"scenes": [_entry(seconds="1")]}, "scenes[0].seconds: expected a number, got '1'"),
        ({"scenes": [_entry(truth={"handle": "h"})]}, "scenes[0].truth.action_part: missing"),
        (
            {"scenes": [_entry(truth={"action_part": "a", "handle": 3})]},
            "scenes[0].truth.handle: expected a non-empty string, got 3",
        ),
        ({"scenes": [_entry(faults={"spectra": {"a": 1}})]}, "scenes[0].faults.spectra: expected"),
        ({"scenes": [_entry(), _entry()]}, "scenes[1].scenario: 's-00' appears twice"),
        (
            {"scenes": [_entry()], "accepted": 2},
            "accepted: expected 1 (the accepted scenes), got 2",
        ),
    ],
)
def test_a_bad_manifest_names_the_file_and_field(
    tmp_path: Path, document: object, message: str
) -> None:
    _check(tmp_path, document, message)


def test_a_manifest_that_is_not_json_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "manifest.json"
    path.write_text('{"scenes": [', encoding="utf-8")
    with pytest.raises(ExecutiveError, match=re.escape(f"{path}: not JSON")):
        SuiteManifest.read(path)


def test_each_entry_kind_writes_its_builders_key_order() -> None:
    truth = Construction("a", "h", "hit")
    verified = SceneEntry(
        "s-00",
        "hit",
        "s-00.json",
        "s-00.v.json",
        accepted=True,
        truth=truth,
        pairs_tried=3,
        attempts=1,
        seconds=1.5,
        scene_seconds=2.0,
        resumed=False,
    )
    head = ["scenario", "tool", "file", "verification", "accepted"]
    tail = ["truth", "pairs_tried", "attempts", "seconds", "scene_seconds", "resumed"]
    assert list(verified.to_json()) == head + tail
    given_up = SceneEntry("s-01", "hit", "s-01.json", "s-01.v.json", attempts=8, resumed=False,
                          scene_seconds=4.0)  # fmt: skip
    assert list(given_up.to_json())[-4:] == ["accepted", "attempts", "resumed", "scene_seconds"]
    faulted = SceneEntry(
        "f-00",
        "hit",
        accepted=True,
        reason="r",
        source_scenario="s-00",
        faults=SensorFaults(),
        truth=truth,
        pairs_tried=3,
        candidates_tried=1,
        seconds=0.5,
    )
    fault_keys = ["reason", "source_scenario", "faults", "truth", "pairs_tried", "candidates_tried"]
    assert list(faulted.to_json())[2:] == ["accepted", *fault_keys, "seconds"]
    assert SceneEntry.from_json(faulted.to_json(), "x") == faulted


def test_marking_a_scene_stale_recounts_and_keeps_the_others(tmp_path: Path) -> None:
    manifest = SuiteManifest(
        (SceneEntry("s-00", accepted=True), SceneEntry("s-01", accepted=True)), suite="s"
    ).counted()
    stale = manifest.marked_stale("s-01")
    assert stale.accepted == 1 and stale.scenes[0] == manifest.scenes[0]
    assert not stale.scenes[1].accepted and stale.scenes[1].stale
    assert list(stale.to_json()) == ["suite", "scenes", "accepted"]
    assert stale.to_json()["scenes"][1] == {"scenario": "s-01", "accepted": False, "stale": True}
    stale.write(tmp_path / "manifest.json")
    assert SuiteManifest.read(tmp_path / "manifest.json") == stale


def test_a_folder_reader_checks_the_accepted_entries_fields(tmp_path: Path) -> None:
    with pytest.raises(ExecutiveError, match=r"^--suite: .*: no manifest\.json \(build one"):
        read_suite_folder(tmp_path, "--suite")
    entries = (SceneEntry("s-00", "hit", "s-00.json", accepted=True), SceneEntry("s-01"))
    SuiteManifest(entries).write(tmp_path / "manifest.json")
    manifest, accepted = read_suite_folder(tmp_path, "--suite")
    assert manifest.name_or(tmp_path) == tmp_path.name
    assert [(where.rsplit(": ", 1)[-1], e.scenario) for where, e in accepted] == [
        ("scenes[0]", "s-00")
    ]
    with pytest.raises(ExecutiveError, match=r"^SUITE: .*scenes\[0\]: verification: missing"):
        read_suite_folder(tmp_path, "SUITE", ("scenario", "verification"))
    (tmp_path / "manifest.json").write_text('{"scenes": [{"scenario": 1}]}', encoding="utf-8")
    with pytest.raises(ExecutiveError, match=r"^--from: .*scenes\[0\]\.scenario: expected"):
        read_suite_folder(tmp_path, "--from")


def test_a_manifest_with_a_bad_byte_names_the_file_and_byte_offset(tmp_path: Path) -> None:
    path = tmp_path / "manifest.json"
    path.write_bytes(b'{"suite": "caf\xe9", "scenes": []}')
    expected = f"{path}: not UTF-8 text: byte 0xe9 at byte offset 14"
    with pytest.raises(ExecutiveError, match=re.escape(expected)) as info:
        SuiteManifest.read(path)
    assert "\n" not in str(info.value)


def test_a_manifest_with_a_byte_order_mark_is_read(tmp_path: Path) -> None:
    path = tmp_path / "manifest.json"
    path.write_bytes(b"\xef\xbb\xbf" + json.dumps({"scenes": [_entry()]}).encode())
    assert [entry.scenario for _, entry in SuiteManifest.read(path).accepted_scenes()] == ["s-00"]
