"""The hostile-input tally's judge, its file damage and checks, and one real case run end to end."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchmarks.hostile_cases import CLASSES, specs
from benchmarks.hostile_inputs import run_case, tally
from benchmarks.hostile_judge import Case, Outcome, exit_code, judge
from benchmarks.hostile_setup import (
    BOM,
    check_cases_kept,
    check_no_temp_files,
    check_unchanged,
    with_bad_byte,
    with_bom,
)
from toolsmith.worlds.errors import FileAccessError
from toolsmith.worlds.files import decode_text

REFUSAL = "toolsmith: error: x.json: not UTF-8 text: byte 0xff at byte offset 3; save it as UTF-8"


def test_a_one_line_refusal_naming_the_file_is_clean() -> None:
    stderr = f"pybullet build time: Jan 29 2025\n{REFUSAL}\n"
    verdict = judge((2,), ("x.json", "byte"), Outcome(2, stderr))
    assert verdict.clean and verdict.why == ""


def test_a_traceback_is_never_clean_and_its_exception_is_named() -> None:
    stderr = (
        'Traceback (most recent call last):\n  File "m.py", line 1, in <module>\n'
        "KeyError: 'success'\n"
    )
    verdict = judge((1, 2), (), Outcome(1, stderr))
    assert not verdict.clean
    assert verdict.why == "traceback: KeyError: 'success'"
    ignored = "Exception ignored in: <_io.TextIOWrapper name='<stdout>'>\nBrokenPipeError: x\n"
    assert not judge((141,), (), Outcome(141, ignored)).clean


def test_an_unexpected_exit_code_is_named_with_the_expected_one() -> None:
    verdict = judge((2,), (), Outcome(0, "", note="it finished before the signal was sent"))
    assert not verdict.clean
    assert verdict.why.startswith("exit 0, expected 2 (it finished before")


def test_a_refusal_must_be_exactly_one_last_line_naming_what_it_should() -> None:
    two = f"{REFUSAL}\n{REFUSAL}\n"
    assert "2 'toolsmith: error:' lines" in judge((2,), (), Outcome(2, two)).why
    not_last = f"{REFUSAL}\nmore output\n"
    assert "not the last line" in judge((2,), (), Outcome(2, not_last)).why
    other_form = "usage: toolsmith plan ...\ntoolsmith plan: error: argument --x\n"
    assert not judge((2,), (), Outcome(2, other_form)).clean
    missing = judge((2,), ("x.json", "magnets"), Outcome(2, REFUSAL))
    assert not missing.clean and "does not name magnets" in missing.why


def test_a_refusal_after_work_is_not_clean_when_it_must_come_first() -> None:
    progress = "done paper-sim-hit-00 fs+h ━━━━ 1/2\n" + REFUSAL
    outcome = Outcome(2, progress)
    assert judge((2,), (), outcome).clean
    late = judge((2,), (), outcome, before_work=True)
    assert not late.clean and late.why.startswith("refused only after starting work: done paper")
    printed = Outcome(2, REFUSAL, stdout="plan: 20 steps\n")
    assert not judge((2,), (), printed, before_work=True).clean
    assert judge((2,), (), Outcome(2, "pybullet build time: x\n" + REFUSAL), before_work=True).clean


def test_a_stop_signal_needs_its_stopped_line_and_an_exit_zero_no_error() -> None:
    stopped = "cases ━━━━ 13/120\r\ntoolsmith: stopped by SIGTERM\n"
    assert judge((143,), (), Outcome(143, stopped)).clean
    assert "no 'toolsmith: stopped by" in judge((143,), (), Outcome(143, "bye\n")).why
    assert not judge((0,), (), Outcome(0, REFUSAL)).clean
    assert judge((137,), (), Outcome(137, "")).clean  # a killed process has nothing to say


def test_lost_results_and_timeouts_are_not_clean() -> None:
    lost = Outcome(2, REFUSAL, lost=["the previous real.json was changed (0 bytes, was 19)"])
    verdict = judge((2,), (), lost)
    assert not verdict.clean and "real.json was changed" in verdict.why
    hung = judge((0, 1), (), Outcome(None, "", seconds=15.0, timed_out=True))
    assert not hung.clean and hung.why == "did not return within 15 s"


def test_a_death_by_signal_exits_as_the_shell_reports_it() -> None:
    assert exit_code(-9) == 137 and exit_code(-15) == 143 and exit_code(2) == 2


def test_the_tally_counts_per_class_and_the_clean_share_of_what_ran() -> None:
    rows = [
        {"class": "outputs", "status": "clean"},
        {"class": "outputs", "status": "not clean"},
        {"class": "pipes", "status": "skipped"},
        {"class": "pipes", "status": "clean"},
    ]
    counts = tally(rows)
    assert counts["classes"]["outputs"] == {"cases": 2, "clean": 1, "not_clean": 1, "skipped": 0}
    assert counts["total"] == {"cases": 4, "clean": 2, "not_clean": 1, "skipped": 1}
    assert counts["clean_pct"] == pytest.approx(66.7)
    assert tally([{"class": "bounds", "status": "skipped"}])["clean_pct"] is None


def test_the_damage_is_one_bad_byte_after_the_anchor_or_a_bom() -> None:
    data = b'{"tool": "flip", "objects": []}\n'
    bad = with_bad_byte(data, b'"tool": "fl')
    assert bad == b'{"tool": "fl\xffip", "objects": []}\n'
    with pytest.raises(FileAccessError, match=r"byte 0xff at byte offset 12"):
        decode_text(bad, "x.json")
    assert len(with_bad_byte(data)) == len(data) + 1
    assert with_bom(data) == BOM + data and with_bom(BOM + data) == BOM + data
    assert decode_text(with_bom(data), "x.json") == data.decode()


def test_the_checks_find_a_changed_file_temporary_files_and_lost_cases(tmp_path: Path) -> None:
    previous = tmp_path / "real.json"
    previous.write_text('{"cases": [{"case": "a"}]}\n', encoding="utf-8")
    unchanged, kept, clean = (
        check_unchanged(previous),
        check_cases_kept(previous),
        check_no_temp_files(tmp_path),
    )
    assert unchanged() is None and kept() is None and clean() is None
    (tmp_path / ".real.json.abc123.tmp").write_text("half", encoding="utf-8")
    previous.write_text(json.dumps({"cases": []}), encoding="utf-8")
    assert "real.json was changed" in str(unchanged())
    assert "keeps 0 cases" in str(kept())
    assert ".real.json.abc123.tmp" in str(clean())


def test_every_class_has_cases_and_names_are_unique() -> None:
    found = specs()
    assert {spec.klass for spec in found} == set(CLASSES)
    names = [(spec.klass, spec.name) for spec in found]
    assert len(names) == len(set(names))


def test_a_real_case_runs_and_is_judged(tmp_path: Path) -> None:
    out = tmp_path / "tree.txt"
    out.mkdir()
    case = Case(("tree", "--out", str(out)), tmp_path, (2,), mention=("tree.txt",),
                checks=(check_unchanged(out),))  # fmt: skip
    outcome = run_case(case, tmp_path / "logs")
    assert outcome.code is not None and not outcome.timed_out
    assert "Traceback" not in outcome.stderr
    piped = run_case(Case(("scenarios",), tmp_path, (141,), closed_stdout=True), tmp_path / "p")
    assert piped.code is not None and piped.stdout == ""
