"""Case records: every stored results file reads and writes back exactly; bad records are named."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import pytest

from toolsmith.planner.benchmark import BenchmarkOptions, TaskCache, run_case
from toolsmith.planner.case_record import CaseRecord, CaseRecordError, read_cases, table3
from toolsmith.planner.construction import Outcome
from toolsmith.planner.scene_sets import generate_scene_sets
from toolsmith.planner.score_table import TableScoreSource

ROOT = Path(__file__).resolve().parents[2]
RESULTS = sorted((ROOT / "benchmarks" / "results").glob("real_*.json")) + sorted(
    (ROOT / "benchmarks" / "results").glob("sim_*.json")
)
DATA = ROOT.parent / "shared" / "data"
needs_data = pytest.mark.skipif(not DATA.is_dir(), reason="../shared/data is absent")


def _stored(path: Path) -> list[dict[str, object]]:
    cases = json.loads(path.read_text(encoding="utf-8"))["cases"]
    assert isinstance(cases, list) and cases
    return cases


def test_the_stored_results_files_are_found() -> None:
    names = {p.name for p in RESULTS}
    assert {"real_60_sets.json", "real_12_sets_all_configs.json", "sim_paper.json"} <= names
    assert {"sim_bench_sample.json", "sim_adapt.json", "sim_faults_trusted.json"} <= names


@pytest.mark.parametrize("path", RESULTS, ids=lambda p: p.name)
def test_every_stored_case_reads_and_writes_back_exactly(path: Path) -> None:
    stored = _stored(path)
    records = read_cases(stored, path.name)
    for raw, record in zip(stored, records, strict=True):
        written = record.to_json()
        assert written == raw
        assert list(written) == list(raw)  # the same keys in the same order
        for mine, theirs in zip(written["attempts"], raw["attempts"], strict=True):  # type: ignore[call-overload]
            assert list(mine) == list(theirs)
        assert json.dumps(written) == json.dumps(raw)


def test_sim_fields_and_outcomes_are_typed() -> None:
    path = ROOT / "benchmarks" / "results" / "sim_faults.json"
    records = read_cases(_stored(path), path.name)
    assert all(r.sim is not None for r in records)
    outcomes = {a.sim.outcome for r in records for a in r.attempts if a.sim is not None}
    assert outcomes <= set(Outcome) and Outcome.SUCCESS in outcomes
    assert {r.task for r in records} != {None}
    sample = ROOT / "benchmarks" / "results" / "sim_bench_sample.json"
    older = read_cases(_stored(sample), sample.name)
    assert all(r.sim is not None and r.sim.choice is None for r in older)
    assert all(r.first_tool is None and r.task is None for r in older)


def test_a_sim_record_pickles_for_the_worker_processes() -> None:
    path = ROOT / "benchmarks" / "results" / "sim_faults.json"
    record = read_cases(_stored(path), path.name)[0]
    assert record.sim is not None and record.sim.phases_wall_s
    copy = pickle.loads(pickle.dumps(record))
    assert copy == record and copy.to_json() == record.to_json()


def test_recoveries_are_stored_only_when_there_were_some() -> None:
    raw = _case()
    first = raw["attempts"][0]  # type: ignore[index]
    assert "recoveries" not in first
    retried = CaseRecord.from_json({**raw, "attempts": [{**first, "recoveries": 2}]}, "here")
    assert retried.attempts[0].sim is not None and retried.attempts[0].sim.recoveries == 2
    assert retried.to_json()["attempts"][0]["recoveries"] == 2  # type: ignore[index]
    plain = CaseRecord.from_json(raw, "here")
    assert plain.attempts[0].sim is not None and plain.attempts[0].sim.recoveries == 0
    assert plain.attempts[0].sim.kind == "" and "kind" not in plain.to_json()["attempts"][0]  # type: ignore[index]
    judged = CaseRecord.from_json({**raw, "attempts": [{**first, "kind": "execution"}]}, "here")
    assert judged.attempts[0].sim is not None and judged.attempts[0].sim.kind == "execution"
    assert judged.to_json()["attempts"][0]["kind"] == "execution"  # type: ignore[index]


def _case(**changes: object) -> dict[str, object]:
    path = ROOT / "benchmarks" / "results" / "sim_adapt.json"
    return {**_stored(path)[0], **changes}


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        ([1], r"here: expected an object, got \[1\]"),
        ({k: v for k, v in _case().items() if k != "status"}, r"here: missing field 'status'"),
        (_case(success=1), r"here: field 'success': expected bool, got 1"),
        (_case(nodes_expanded=-1), r"'nodes_expanded': expected a whole number >= 0, got -1"),
        (_case(nodes_expanded=True), r"'nodes_expanded': expected int, got True"),
        (_case(truth=["a"]), r"here: field 'truth': expected \[part, handle\], got \['a'\]"),
        (_case(attempts={}), r"here: field 'attempts': expected a list"),
        (
            _case(attempts=[{**_case()["attempts"][0], "outcome": "won"}]),  # type: ignore[index]
            r"here: attempts\[0\]: field 'outcome': expected one of success, attach_failed",
        ),
        (
            _case(success=False, trusted_success=True),
            r"here: field 'trusted_success': true but 'success' is false",
        ),
        (_case(wall_s=float("inf")), r"here: field 'wall_s': expected a finite number, got inf"),
        (_case(search_seconds="1"), r"here: field 'search_seconds': expected float, got '1'"),
        (_case(phases_wall_s=[]), r"here: field 'phases_wall_s': expected \{phase: seconds\}"),
        ({k: v for k, v in _case().items() if k != "task"}, r"here: missing field 'task'"),
        ({k: v for k, v in _case().items() if k != "sim_s"}, r"here: missing field 'sim_s'"),
        (
            _case(attempts=[{k: v for k, v in _case()["attempts"][0].items() if k != "outcome"}]),  # type: ignore[index]
            r"here: attempts\[0\]: missing field 'outcome'",
        ),
        (
            _case(attempts=[{**_case()["attempts"][0], "phi": "high"}]),  # type: ignore[index]
            r"here: attempts\[0\]: field 'phi': expected float, got 'high'",
        ),
        (
            _case(attempts=[{**_case()["attempts"][0], "recoveries": -1}]),  # type: ignore[index]
            r"here: attempts\[0\]: field 'recoveries': expected a whole number >= 0, got -1",
        ),
    ],
)
def test_bad_records_name_the_field(raw: object, message: str) -> None:
    with pytest.raises(CaseRecordError, match=message):
        CaseRecord.from_json(raw, "here")


def test_every_field_of_a_case_is_required_and_named_with_the_file_and_index() -> None:
    raw = _case()
    for key in raw:
        broken = [raw, {k: v for k, v in raw.items() if k != key}]
        with pytest.raises(CaseRecordError) as missing:
            read_cases(broken, "out.json", simulated=True)
        assert str(missing.value) == f"out.json: cases[1]: missing field {key!r}"


def test_which_benchmark_a_case_belongs_to_is_checked_when_asked() -> None:
    sim = _case()
    real_path = ROOT / "benchmarks" / "results" / "real_12_sets_all_configs.json"
    real = _stored(real_path)[0]
    assert CaseRecord.from_json(sim, "here", simulated=True).sim is not None
    assert CaseRecord.from_json(real, "here", simulated=False).sim is None
    with pytest.raises(CaseRecordError, match=r"here: missing field 'seed'"):
        CaseRecord.from_json(real, "here", simulated=True)
    with pytest.raises(CaseRecordError, match=r"here: field 'seed': unexpected in a bench real"):
        CaseRecord.from_json(sim, "here", simulated=False)
    attempt = {**real["attempts"][0], "outcome": "success"}  # type: ignore[index]
    with pytest.raises(CaseRecordError, match=r"attempts\[0\]: field 'outcome': unexpected"):
        CaseRecord.from_json({**real, "attempts": [attempt]}, "here", simulated=False)


def test_table3_counts_trusted_and_all_successes() -> None:
    path = ROOT / "benchmarks" / "results" / "sim_faults.json"
    records = read_cases(_stored(path), path.name)
    head, rows = table3(records, ["fs+h"], lambda name: True)
    assert head == ["tool", "fs+h trusted", "fs+h escalated"]
    last = rows[-1]
    trusted = sum(r.trusted_success for r in records)
    assert last == ["**all**", f"{trusted}/60", "41/60"]
    assert table3(records, ["fs+h", "h"], lambda name: name != "fs+h")[1][-1][1:] == [
        "-",
        "41/60",
        "-",
        "-",
    ]


@needs_data
def test_a_fresh_run_writes_the_stored_records() -> None:
    """bench real's stored cases (sets of ``bench sets --seed 0``) come out the same today."""
    path = ROOT / "benchmarks" / "results" / "real_60_sets.json"
    stored = {(c["case"], c["config"]): c for c in _stored(path)}
    scores = TableScoreSource(DATA / "robogyver" / "scores")
    options = BenchmarkOptions(DATA / "robogyver" / "pddl", DATA / "robogyver" / "scores", ())
    cache = TaskCache(options.pddl_root)
    scenes = [s for s in generate_scene_sets(scores, 10, 0) if s.name in ("flip_00", "hit_01")]
    assert len(scenes) == 2
    for scene in scenes:
        fresh = run_case(scene, "fs+h", options, cache, scores).to_json()
        old = dict(stored[(scene.name, "fs+h")])
        for record in (fresh, old):
            record.pop("search_seconds")
            for attempt in record["attempts"]:  # type: ignore[attr-defined]
                attempt.pop("seconds")
        assert fresh == old
