"""The entry: the command table, ``--version``, defaults in every help, a closed pipe, bad input."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

import toolsmith
from toolsmith.executive.cli.main import build_parser, dispatch, main

ROOT = Path(__file__).resolve().parents[3]


def _commands(
    parser: argparse.ArgumentParser, prefix: str = "toolsmith"
) -> Iterator[tuple[str, argparse.ArgumentParser]]:
    """Yield every parser under ``parser`` (itself included) with its command line."""
    yield prefix, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _commands(sub, f"{prefix} {name}")


def _option_helps(parser: argparse.ArgumentParser) -> Iterator[tuple[argparse.Action, str]]:
    """Yield each option of ``parser`` with its help text as ``--help`` prints it."""
    formatter = parser._get_formatter()
    for action in parser._actions:
        if action.help is argparse.SUPPRESS or isinstance(action, argparse._SubParsersAction):
            continue
        if isinstance(action, argparse._HelpAction | argparse._VersionAction):
            continue
        yield action, formatter._expand_help(action)


ALL = list(_commands(build_parser()))
BENCH_REAL = ["--sets", "x", "--pddl", "x", "--scores", "x", "--out", "o"]


def test_every_command_has_a_handler() -> None:
    groups = {line for line, p in ALL if p._subparsers is not None}
    leaves = [(line, p) for line, p in ALL if line not in groups]
    assert len(leaves) == 17
    for line, parser in leaves:
        assert callable(parser.get_default("handler")), line


@pytest.mark.parametrize(("line", "parser"), ALL, ids=[line for line, _ in ALL])
def test_every_help_shows_every_default_once(line: str, parser: argparse.ArgumentParser) -> None:
    for action, text in _option_helps(parser):
        name = action.option_strings[0] if action.option_strings else action.dest
        assert text.count("(default") <= 1, f"{line} {name}: {text}"
        if action.default not in (None, False) and (action.option_strings or action.nargs):
            assert f"(default: {action.default})" in text, f"{line} {name}: {text}"
        elif action.default is None and not action.required and action.nargs != 0:
            # None says nothing by itself: the words must say what happens without the option
            assert "default" in text, f"{line} {name}: {text}"


@pytest.mark.parametrize(
    ("argv", "shown"),
    [
        (["bench", "real", "--help"], "worker processes (default: 1)"),
        (["bench", "sets", "--help"], "cases per tool (default: 10)"),
        (["suite", "build", "--help"], "draws per scene before giving it up (default: 60)"),
        (["suite", "build", "--help"], "suite seed (default: 0)"),
        (["suite", "build", "--help"], "paper-sim or adapt-sim (default: paper-sim)"),
        (["run", "--help"], "(default: 900.0)"),
    ],
)
def test_hidden_defaults_are_shown(
    argv: list[str], shown: str, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "300")  # one option a line, so the words are not broken
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 0
    assert shown in capsys.readouterr().out


def test_shared_options_keep_their_defaults() -> None:
    parser = build_parser()
    parse = parser.parse_args
    assert parse(["bench", "sets", "--scores", "s", "--out", "o"]).seed == 0
    assert parse(["bench", "sim", "--suite", "s", "--out", "o"]).jobs == 1
    assert parse(["bench", "sim", "--suite", "s", "--out", "o"]).models is None
    assert parse(["run"]).budget is None and parse(["run"]).seed is None
    assert parse(["suite", "build", "--out", "o"]).max_attempts == 60
    assert parse(["report", "r.json"]).out == "report.md"
    assert parse(["train"]).out is None and parse(["train"]).seed == 0


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == f"toolsmith {toolsmith.__version__}"


def test_a_closed_pipe_ends_the_command_quietly_with_141() -> None:
    # A real pipe whose reader is gone before the command writes: every write fails (EPIPE).
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        done = subprocess.run(
            [sys.executable, "-m", "toolsmith", "plan", "--json"],
            cwd=ROOT,
            stdout=write_end,
            stderr=subprocess.PIPE,
            text=True,
            timeout=120,
            check=False,
        )
    finally:
        os.close(write_end)
    assert done.returncode == 141
    assert done.stderr == ""


@pytest.mark.parametrize(
    "argv",
    [
        ["bench", "real", *BENCH_REAL, "--jobs", "0"],
        ["bench", "sim", "--suite", "s", "--out", "o", "--jobs", "0"],
        ["suite", "build", "--out", "o", "--jobs", "0"],
        ["suite", "verify", "s", "--jobs", "-1"],
        ["bench", "real", *BENCH_REAL, "--budget", "0"],
        ["bench", "sim", "--suite", "s", "--out", "o", "--budget", "0"],
    ],
)
def test_jobs_and_budget_below_one_are_usage_errors(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "expected a whole number >= 1" in err and "Traceback" not in err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["plan", "only-a-domain.pddl"], "give both DOMAIN and PROBLEM"),
        (["bench", "real", *BENCH_REAL, "--config", "nope"], "nope"),
        (["bench", "sets", "--scores", "x", "--out", "o", "--per-tool", "0"], "--per-tool"),
        (["report", "/nonexistent/results.json"], "cannot read results file"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("toolsmith: error: ") and message in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_ctrl_c_in_a_command_exits_130(capsys: pytest.CaptureFixture[str]) -> None:
    def interrupted(args: argparse.Namespace) -> int:
        raise KeyboardInterrupt

    assert dispatch(argparse.Namespace(handler=interrupted)) == 130
    assert capsys.readouterr().err == "toolsmith: interrupted\n"


@pytest.mark.parametrize(("signum", "code"), [("SIGTERM", 143), ("SIGHUP", 129)])
def test_a_stop_signal_in_any_command_is_a_ctrl_c_with_its_own_code(
    signum: str, code: int, capsys: pytest.CaptureFixture[str]
) -> None:
    import signal

    seen: list[str] = []

    def handler(args: argparse.Namespace) -> int:
        try:
            os.kill(os.getpid(), getattr(signal, signum))
            signal.pause()  # never reached: the signal raises first
        except KeyboardInterrupt:
            seen.append("interrupted")  # a command keeps its partial results here
            raise
        return 0

    before = signal.getsignal(signal.SIGTERM)
    assert dispatch(argparse.Namespace(handler=handler)) == code
    assert seen == ["interrupted"]
    assert capsys.readouterr().err == f"toolsmith: stopped by {signum}\n"
    assert signal.getsignal(signal.SIGTERM) is before  # the command's handlers are undone


def test_an_os_error_no_command_checked_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    import errno

    def handler(args: argparse.Namespace) -> int:
        raise OSError(errno.ENOSPC, "No space left on device", "out.csv")

    assert dispatch(argparse.Namespace(handler=handler)) == 2
    assert capsys.readouterr().err == (
        "toolsmith: error: out.csv: the disk is full (no space left on the device)\n"
    )


def test_a_dead_worker_is_one_line_and_exit_1(capsys: pytest.CaptureFixture[str]) -> None:
    import signal
    from concurrent.futures import ProcessPoolExecutor

    def handler(args: argparse.Namespace) -> int:
        with ProcessPoolExecutor(max_workers=1) as pool:
            # The worker kills itself: what the kernel's out-of-memory killer does to one.
            pool.submit(abs, 1).result()  # the worker is up
            pid = next(iter(pool._processes))
            os.kill(pid, signal.SIGKILL)
            pool.submit(abs, -1).result()
        return 0

    assert dispatch(argparse.Namespace(handler=handler)) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("toolsmith: error: a worker process died before its case finished")


def test_a_simulator_commands_error_is_its_only_line_on_stderr(tmp_path: Path) -> None:
    # pybullet prints a build-time banner on stderr when imported; the entry silences it.
    (tmp_path / "view.png").mkdir()
    done = subprocess.run(
        [sys.executable, "-m", "toolsmith", "snapshot", "cooking-flip-eggs", "--out", "view.png"],
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2
    assert done.stderr == "toolsmith: error: --out view.png: is a folder; expected a file name\n"
