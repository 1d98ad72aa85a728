"""``toolsmith run`` and ``toolsmith tree`` from the command line: exit codes, trace, summary."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from toolsmith.executive.cli.main import main
from toolsmith.executive.trace import read_trace, without_wall_clock
from toolsmith.planner.construction import Construction, Outcome
from toolsmith.worlds.scenario import builtin_scenarios


def _small_scenario_file(folder: Path, keep: list[str], name: str) -> Path:
    data = json.loads(builtin_scenarios()["woodworking-hit-nail"].read_text())
    data["name"] = name
    data["objects"] = [o for o in data["objects"] if o["name"] in keep]
    data.pop("truth", None)
    path = folder / f"{name}.json"
    path.write_text(json.dumps(data))
    return path


def test_a_run_that_succeeds_exits_0_with_a_summary_and_a_complete_trace(
    fast_models: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    trace = tmp_path / "hit.jsonl"
    code = main(
        ["run", "woodworking-hit-nail", "--models", str(fast_models), "--trace", str(trace)]
    )
    out = capsys.readouterr().out
    assert code == 0
    assert "success: the hit task is done" in out and "nodes expanded" in out
    assert f"trace: {trace}" in out
    events = read_trace(trace)
    assert events[0]["event"] == "start" and events[-1]["event"] == "summary"
    assert events[-1]["complete"] is True and events[-1]["success"] is True
    summary = json.loads(trace.with_suffix(".summary.json").read_text())
    assert summary["outcome"] == "success"


def test_a_run_that_cannot_be_done_exits_1_and_the_trace_goes_to_the_default_place(
    fast_models: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    scenario = _small_scenario_file(
        tmp_path, ["yellow_foam", "screwdriver_small", "purple_block"], "hit-nothing-works"
    )
    monkeypatch.chdir(tmp_path)
    code = main(["run", str(scenario), "--models", str(fast_models), "--budget", "2"])
    out = capsys.readouterr().out
    assert code == 1
    assert "task not done" in out and "(budget)" in out and "2 failed" in out
    default = tmp_path / "traces" / "hit-nothing-works-3.jsonl"
    assert read_trace(default)[-1]["failed_attempts"] == 2


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "no-such-scenario"], "unknown scenario 'no-such-scenario'"),
        (["run", "--seed", "-1"], "--seed: expected an integer >= 0"),
        (["run", "--models", "/nonexistent/models"], "toolsmith train --out /nonexistent/models"),
        (["run", "--operator", "/nonexistent/script.txt"], "cannot read the operator script"),
        (["tree", "--out", "/nonexistent/dir/tree.txt"], "--out: /nonexistent/dir: no such folder"),
    ],
)
def test_bad_input_exits_2_with_one_line(
    argv: list[str], message: str, fast_models: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    if argv[0] == "run" and "--models" not in argv:
        argv = [*argv, "--models", str(fast_models)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("budget", ["0", "x"])
def test_a_bad_budget_is_a_usage_error(budget: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["run", "--budget", budget])
    assert exit_info.value.code == 2
    assert "expected a whole number >= 1" in capsys.readouterr().err


@pytest.mark.parametrize("flag", ["--timeout", "--action-timeout"])
@pytest.mark.parametrize("value", ["0", "-1", "soon"])
def test_a_bad_timeout_is_a_usage_error(
    flag: str, value: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["run", flag, value])
    assert exit_info.value.code == 2
    assert "expected seconds > 0" in capsys.readouterr().err


def test_the_run_timeout_stops_the_run_with_exit_1(
    fast_models: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    trace = tmp_path / "t.jsonl"
    argv = ["run", "--models", str(fast_models), "--timeout", "1", "--trace", str(trace)]
    assert main(argv) == 1
    assert "longer than 1 s (timeout)" in capsys.readouterr().out
    summary = json.loads(trace.with_suffix(".summary.json").read_text())
    assert summary["success"] is False and summary["complete"] is True


def test_tree_draws_ascii_and_dot_with_an_example_plan(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["tree"]) == 0
    ascii_art = capsys.readouterr().out
    assert "Run until done" in ascii_art and "No plan yet" in ascii_art
    assert main(["tree", "cooking-flip-eggs", "--dot", "--out", str(tmp_path / "t.dot")]) == 0
    dot = (tmp_path / "t.dot").read_text()
    assert dot.startswith("digraph") and "join-flip metal_square tongs" in dot
    assert '"Plan 1"' in dot or "Plan 1" in dot


def test_two_processes_with_different_hash_seeds_write_the_same_trace(
    fast_models: Path, tmp_path: Path
) -> None:
    # Sets of strings iterate in a per-process order: nothing the run decides may depend on it.
    traces = []
    for hash_seed in ("1", "2"):
        trace = tmp_path / f"run-{hash_seed}.jsonl"
        argv = ["run", "woodworking-hit-nail", "--models", str(fast_models), "--trace", str(trace)]
        done = subprocess.run(
            [sys.executable, "-m", "toolsmith", *argv],
            env={**os.environ, "PYTHONHASHSEED": hash_seed},
            cwd=Path(__file__).resolve().parents[3],
            capture_output=True,
            text=True,
            timeout=300,
            check=False,
        )
        assert done.returncode == 0, done.stderr[-2000:]
        traces.append(without_wall_clock(read_trace(trace)))
    assert traces[0] == traces[1]


def test_the_attempts_table_names_each_attempts_tool() -> None:
    from rich.console import Console

    from toolsmith.executive.behaviours.records import AttemptRecord
    from toolsmith.executive.cli.run_view import attempts_table

    attempts = (
        AttemptRecord(
            1, Construction("hit", "coin", "pliers", True, 1.0), Outcome.USE_FAILED, "nail 1 mm"
        ),
        AttemptRecord(
            2, Construction("screw", "coin", "pliers", True, 0.9), Outcome.SUCCESS, "turned 110 deg"
        ),
    )
    console = Console(width=200, record=True)
    console.print(attempts_table(attempts))
    rows = [line for line in console.export_text().splitlines() if "coin" in line]
    cells = [[c.strip() for c in row.split("│")[1:3]] for row in rows]
    assert cells == [["1", "hit"], ["2", "screw"]]


def test_the_summary_splits_the_failed_attempts_by_kind_and_counts_the_recoveries() -> None:
    from rich.console import Console

    from toolsmith.executive.behaviours.records import AttemptRecord
    from toolsmith.executive.cli.run_view import attempts_table, print_summary
    from toolsmith.executive.runner import RunResult

    def attempt(n: int, outcome: Outcome, kind: str, recoveries: int) -> AttemptRecord:
        built = Construction("hit", f"part{n}", "pliers", True, 1.0)
        return AttemptRecord(n, built, outcome, "why", kind=kind, recoveries=recoveries)

    attempts = (
        attempt(1, Outcome.ATTACH_FAILED, "execution", 2),
        attempt(2, Outcome.ATTACH_FAILED, "rule", 0),
        attempt(3, Outcome.USE_FAILED, "construction", 0),
        attempt(4, Outcome.SUCCESS, "", 1),
    )
    result = RunResult("s", 0, True, "success", "done", attempts, 9, 1.0, 2.0, 3)
    console = Console(width=200, record=True)
    print_summary(console, result)
    console.print(attempts_table(attempts))
    text = console.export_text()
    assert "attempts: 4 (3 failed: 1 rule, 1 construction, 1 execution); recoveries: 3;" in text
    rows = [line for line in text.splitlines() if "│ part" in line]
    assert [[c.strip() for c in row.split("│")[7:9]] for row in rows] == [
        ["execution", "2"], ["rule", "0"], ["construction", "0"], ["-", "1"]
    ]  # fmt: skip


def _wait_for_event(trace: Path, event: str, process: subprocess.Popen[str]) -> None:
    """Wait until the trace holds ``event`` (the run is under way), or fail if the run ends.

    While the run goes on its trace is ``<trace>.partial``; it becomes ``trace`` at the end.
    """
    live = trace.with_name(trace.name + ".partial")
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline:
        assert process.poll() is None, "the run ended before it could be stopped"
        if live.exists() and f'"event": "{event}"' in live.read_text():
            return
        time.sleep(0.05)
    pytest.fail(f"no {event} event in {trace} within 240 s")


def test_sigterm_stops_a_run_like_ctrl_c_with_exit_143(fast_models: Path, tmp_path: Path) -> None:
    trace = tmp_path / "term.jsonl"
    argv = ["run", "cooking-flip-eggs", "--models", str(fast_models), "--trace", str(trace)]
    process = subprocess.Popen(
        [sys.executable, "-m", "toolsmith", *argv],
        cwd=Path(__file__).resolve().parents[3],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        _wait_for_event(trace, "trajectory", process)  # the arm is moving
        process.send_signal(signal.SIGTERM)
        out, err = process.communicate(timeout=120)
    finally:
        process.kill()
    assert process.returncode == 143, err[-2000:]
    assert "task not done" in out and "nodes expanded" in out and f"trace: {trace}" in out
    assert "Traceback" not in err and "stopped by SIGTERM" in err
    events = read_trace(trace)
    assert events[-1]["event"] == "summary" and events[-1]["complete"] is False
    summary = json.loads(trace.with_suffix(".summary.json").read_text())
    assert summary["complete"] is False and summary["outcome"] == "aborted"
    assert summary["reason"] == "interrupted (SIGTERM); motion stopped smoothly"
    assert "error" not in summary  # the one fact is said once, in the reason
    assert summary["ticks"] > 0 and "wall_s" in summary


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
def test_a_stop_signal_is_passed_on_to_the_ctrl_c_handler(signum: signal.Signals) -> None:
    from toolsmith.executive.cli.signals import StopSignals

    calls: list[int] = []
    before = signal.signal(signal.SIGINT, lambda s, f: calls.append(s))
    try:
        with StopSignals() as stop:
            signal.raise_signal(signum)
        assert calls == [signum] and stop.received == signum
        assert stop.exit_code() == 128 + signum
        assert signal.getsignal(signum) is not stop._handle  # restored on exit
    finally:
        signal.signal(signal.SIGINT, before)


def test_a_stop_signal_outside_a_run_interrupts_as_ctrl_c_does() -> None:
    from toolsmith.executive.cli.signals import StopSignals

    with pytest.raises(KeyboardInterrupt), StopSignals() as stop:
        signal.raise_signal(signal.SIGTERM)
    assert stop.received == signal.SIGTERM
