"""Tests of the ``toolsmith`` command line, run in-process through ``executive.cli.main.main``."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from toolsmith.executive.cli.main import main

DOMAIN = """\
(define (domain coin)
  (:requirements :strips)
  (:predicates (coin) (tea))
  (:action buy :parameters () :precondition (coin) :effect (and (tea) (not (coin)))))
"""

PROBLEM = """\
(define (problem coin1) (:domain coin)
  (:init (coin))
  (:goal (and (tea))))
"""


def write(tmp_path: Path, name: str, text: str) -> str:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return str(path)


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(code: int, out: str, err: str, pattern: str) -> None:
    assert code == 2
    assert out == ""
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("toolsmith: error: ")
    assert re.search(pattern, lines[0]), lines[0]


def test_plan_without_arguments_plans_the_embedded_task(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, out, err = run(["plan"], capsys)
    assert code == 0, err
    assert "join-flip" in out
    assert out.startswith("plan: ")
    assert "construction: flip from action part" in out


def test_plan_json_has_the_documented_keys(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(["plan", "--json"], capsys)
    assert code == 0, err
    report = json.loads(out)
    assert {"status", "plan", "construction", "expanded", "generated", "evaluated", "seconds"} <= (
        set(report)
    )
    assert report["status"] == "solved"
    assert any(step.startswith("(join-flip ") for step in report["plan"])
    assert report["construction"]["tool"] == "flip"
    assert all(isinstance(report[k], int) for k in ("expanded", "generated", "evaluated"))
    assert isinstance(report["seconds"], float)


def test_plan_of_a_small_task_without_scores(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    domain, problem = write(tmp_path, "d.pddl", DOMAIN), write(tmp_path, "p.pddl", PROBLEM)
    code, out, err = run(["plan", domain, problem, "--json"], capsys)
    assert code == 0, err
    report = json.loads(out)
    assert report["plan"] == ["(buy)"]
    assert report["feature_score"] is False
    assert report["construction"] is None


def test_unsolvable_task_exits_one(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    domain = write(tmp_path, "d.pddl", DOMAIN)
    problem = write(tmp_path, "p.pddl", PROBLEM.replace("(:init (coin))", "(:init)"))
    code, out, err = run(["plan", domain, problem], capsys)
    assert code == 1
    assert out.startswith("no plan (unsolvable)")
    assert err == ""


def test_missing_domain_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "nope.pddl"
    problem = write(tmp_path, "p.pddl", PROBLEM)
    code, out, err = run(["plan", str(missing), problem], capsys)
    assert_one_line_error(code, out, err, re.escape(f"{missing}: no such file"))


def test_bad_pddl(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    domain = write(tmp_path, "d.pddl", DOMAIN.replace("(tea))\n", "(tea)\n"))
    problem = write(tmp_path, "p.pddl", PROBLEM)
    code, out, err = run(["plan", domain, problem], capsys)
    assert_one_line_error(code, out, err, re.escape(domain) + r":\d+:\d+: syntax error")


def test_unknown_predicate_in_problem(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    domain = write(tmp_path, "d.pddl", DOMAIN)
    problem = write(tmp_path, "p.pddl", PROBLEM.replace("(tea)", "(teaa)"))
    code, out, err = run(["plan", domain, problem], capsys)
    assert_one_line_error(code, out, err, r"unknown predicate 'teaa' \(known: tea, coin\) in :goal")


def test_unknown_set_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "nope.json"
    code, out, err = run(["plan", "--set", str(missing)], capsys)
    assert_one_line_error(code, out, err, re.escape(f"{missing}: no such manifest"))


def test_set_without_scores(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    domain, problem = write(tmp_path, "d.pddl", DOMAIN), write(tmp_path, "p.pddl", PROBLEM)
    manifest = write(tmp_path, "set.json", "{}")
    code, out, err = run(["plan", domain, problem, "--set", manifest], capsys)
    assert_one_line_error(code, out, err, re.escape("--set needs --scores DIR"))


def test_domain_without_problem(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    domain = write(tmp_path, "d.pddl", DOMAIN)
    code, out, err = run(["plan", domain], capsys)
    assert_one_line_error(code, out, err, re.escape("give both DOMAIN and PROBLEM, or neither"))


def test_missing_score_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "scores"
    code, out, err = run(["plan", "--scores", str(missing)], capsys)
    assert_one_line_error(code, out, err, re.escape(f"{missing}: no such score folder"))


def test_score_folder_without_tables(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(["plan", "--scores", str(tmp_path)], capsys)
    shape = tmp_path / "shape.csv"
    assert_one_line_error(code, out, err, re.escape(f"{shape}: no such file"))


def test_bad_manifest(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    manifest = write(tmp_path, "set.json", '{"tool": "flip",\n "objects": [}')
    code, out, err = run(["plan", "--set", manifest], capsys)
    assert_one_line_error(code, out, err, re.escape(manifest) + r":2:\d+: invalid JSON")


def test_bad_search_options_exit_two(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(["plan", "--search", "wastar", "--weight", "0.5"], capsys)
    assert_one_line_error(code, out, err, re.escape("weight must be >= 1, got 0.5"))
    code, out, err = run(["plan", "--time-limit", "0"], capsys)
    assert_one_line_error(code, out, err, re.escape("time limit must be > 0 seconds"))


@pytest.mark.parametrize(
    "argv",
    [["--help"], ["plan", "--help"], ["bench", "real", "--help"], ["bench", "sets", "--help"]],
)
def test_help_exits_zero(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 0
    out, _ = capsys.readouterr()
    assert out.startswith("usage: toolsmith")


def test_unknown_command_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["frobnicate"])
    assert exit_info.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_script_reports_a_missing_file_without_traceback(tmp_path: Path) -> None:
    script = Path(sys.executable).parent / "toolsmith"
    command = [str(script)] if script.exists() else [sys.executable, "-m", "toolsmith"]
    missing = tmp_path / "missing.pddl"
    done = subprocess.run(
        [*command, "plan", str(missing), str(missing)],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    assert done.stderr.strip() == f"toolsmith: error: {missing}: no such file"
    assert done.stdout == ""


def test_real_flip_task_names_real_objects(
    shared_data: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cooking = shared_data / "robogyver" / "pddl" / "cooking"
    manifest = shared_data / "examples" / "flip_example.json"
    argv = [
        "plan",
        str(cooking / "domain.pddl"),
        str(cooking / "flip" / "task01.pddl"),
        "--scores",
        str(shared_data / "robogyver" / "scores"),
        "--set",
        str(manifest),
        "--json",
    ]
    code, out, err = run(argv, capsys)
    assert code == 0, err
    report = json.loads(out)
    assert report["status"] == "solved"
    assert report["feature_score"] is True
    objects = json.loads(manifest.read_text(encoding="utf-8"))["objects"]
    construction = report["construction"]
    assert construction["tool"] == "flip"
    assert construction["action_part"] in objects
    assert construction["handle"] in objects
    assert construction["action_part"] != construction["handle"]
    assert not any(re.search(r"\bobj\d\b", step) for step in report["plan"])
    joins = [step for step in report["plan"] if step.startswith("(join-flip ")]
    assert joins == [f"(join-flip {construction['action_part']} {construction['handle']})"]
