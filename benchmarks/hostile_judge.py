"""What a hostile-input case is, what running it gave, and whether the command handled it cleanly.

A case is one ``toolsmith`` command line run on a bad input or in a bad situation (an unwritable
output, a file with a byte that is not UTF-8, a stop signal, a closed stdout). :func:`judge`
says whether the command handled it cleanly: no traceback, the expected exit code, an error that
is one line starting ``toolsmith: error:`` (or ``toolsmith: stopped by``), naming what it should,
and nothing lost (the checks a case runs afterwards found nothing).
"""

from __future__ import annotations

import re
import signal
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

__all__ = [
    "ERROR_PREFIX",
    "EXIT_BAD_INPUT",
    "EXIT_BROKEN_PIPE",
    "STOP_PREFIX",
    "Case",
    "Outcome",
    "Stop",
    "Verdict",
    "exit_code",
    "judge",
    "stderr_lines",
]

ERROR_PREFIX = "toolsmith: error:"
"""How the one line of a refused command starts."""
STOP_PREFIX = "toolsmith: stopped by"
"""How the last line of a command stopped by SIGTERM or SIGHUP starts."""
EXIT_BAD_INPUT = 2
EXIT_BROKEN_PIPE = 141
SIGNAL_EXITS = {128 + int(signal.SIGTERM), 128 + int(signal.SIGHUP)}
"""143 and 129: a command stopped smoothly by SIGTERM or SIGHUP."""
KILLED = 128 + int(signal.SIGKILL)
"""137: a process killed by SIGKILL (nothing of its own to judge on stderr)."""

IMPORT_NOISE = ("pybullet build time:",)
"""Lines a library prints when it is imported: no sign that the command did any work."""
EXCEPTION_LINE = re.compile(r"^[A-Za-z_][\w.]*(Error|Exception|Interrupt|Exit)\b")
"""The line of a traceback that names the exception (``KeyError: 'success'``)."""

Check = Callable[[], str | None]
"""A look after the run: what was lost, in words, or None."""


@dataclass(frozen=True)
class Stop:
    """A signal the runner sends to the command once it is under way.

    Attributes:
        signum: The signal (SIGTERM, SIGHUP, SIGKILL).
        ready: Given the command's process id, True once it is far enough (a results file
            saved, a trace started, its workers up).
        wait_s: The longest wait for ``ready`` before the signal is sent anyway.
        workers: Whether the command's child processes must be gone after it exits.
    """

    signum: int
    ready: Callable[[int], bool]
    wait_s: float = 30.0
    workers: bool = False


@dataclass(frozen=True)
class Case:
    """One hostile case: a command line, what a clean answer is, and what to check after it.

    Attributes:
        argv: The arguments after ``toolsmith``.
        cwd: The folder the command runs in.
        expected: The exit codes of a clean answer.
        mention: Words the error line must contain (case-insensitive): a file, a field.
        before_work: A refusal must come before any work: nothing on stdout, nothing on stderr
            but the error line (a results file refused only after its cases ran loses them).
        timeout_s: The longest the command may take; a case that takes longer is not clean.
        closed_stdout: Run with a stdout pipe whose reading end is closed.
        stop: A signal to send while the command runs.
        checks: Looks after the run for what was lost.
        cleanup: Run after the checks whatever happened (unmounting a file system).
    """

    argv: tuple[str, ...]
    cwd: Path
    expected: tuple[int, ...]
    mention: tuple[str, ...] = ()
    before_work: bool = False
    timeout_s: float = 60.0
    closed_stdout: bool = False
    stop: Stop | None = None
    checks: tuple[Check, ...] = ()
    cleanup: tuple[Callable[[], None], ...] = ()


@dataclass
class Outcome:
    """What running a case gave.

    Attributes:
        code: The exit code (128 + the signal for a process killed by one), None on a timeout.
        stderr: Everything the command wrote to stderr.
        stdout: Everything it wrote to stdout.
        seconds: Wall time of the run.
        timed_out: Whether the runner stopped it at the case's timeout.
        lost: What the checks after the run found (results gone, temporary files, orphans).
        note: Anything the runner noticed (the command finished before its signal was sent).
    """

    code: int | None
    stderr: str
    stdout: str = ""
    seconds: float = 0.0
    timed_out: bool = False
    lost: list[str] = field(default_factory=list)
    note: str = ""


@dataclass(frozen=True)
class Verdict:
    """Whether a case was handled cleanly, and why not."""

    clean: bool
    why: str


def exit_code(returncode: int) -> int:
    """Return a subprocess's exit code as a shell reports it: 128 + N for a death by signal N."""
    return 128 - returncode if returncode < 0 else returncode


def stderr_lines(stderr: str) -> list[str]:
    """Return the non-blank lines of ``stderr`` (progress bars' carriage returns split too)."""
    lines = stderr.replace("\r", "\n").split("\n")
    return [line.rstrip() for line in lines if line.strip()]


def _traceback(stderr: str) -> str | None:
    """Return the exception line of a Python traceback (or an ignored exception), if any."""
    if "Traceback (most recent call last)" not in stderr and "Exception ignored" not in stderr:
        return None
    lines = stderr_lines(stderr)
    raised = [line for line in lines if EXCEPTION_LINE.match(line)]
    found = raised[-1] if raised else (lines[-1] if lines else "traceback")
    return found[:160]


def _message(code: int, lines: list[str], mention: tuple[str, ...]) -> str | None:
    """Return what is wrong with the command's message for exit ``code``, else None."""
    errors = [line for line in lines if line.startswith(ERROR_PREFIX)]
    if code == EXIT_BAD_INPUT:
        if len(errors) != 1:
            last = lines[-1][:160] if lines else "nothing on stderr"
            return f"{len(errors)} '{ERROR_PREFIX}' lines (last line: {last})"
        if lines[-1] != errors[0]:
            return f"the error is not the last line: {lines[-1][:160]}"
        missing = [word for word in mention if word.lower() not in errors[0].lower()]
        if missing:
            return f"the error does not name {', '.join(missing)}: {errors[0][:160]}"
        return None
    if code in SIGNAL_EXITS:
        if not lines or not lines[-1].startswith(STOP_PREFIX):
            last = lines[-1][:160] if lines else "nothing on stderr"
            return f"no '{STOP_PREFIX} ...' last line (last line: {last})"
        return None
    if code != KILLED and errors:
        return f"exit {code} with an error line: {errors[0][:160]}"
    return None


def _worked_first(lines: list[str], stdout: str) -> str | None:
    """Return what a refused command printed besides its error (a sign it worked first)."""
    printed = [line for line in stdout.splitlines() if line.strip()]
    printed += [
        line
        for line in lines[:-1]
        if not line.startswith(IMPORT_NOISE) and not line.startswith(ERROR_PREFIX)
    ]
    return f"refused only after starting work: {printed[0][:130]}" if printed else None


def judge(
    expected: tuple[int, ...],
    mention: tuple[str, ...],
    outcome: Outcome,
    before_work: bool = False,
) -> Verdict:
    """Say whether the command handled its case cleanly.

    Args:
        expected: The exit codes of a clean answer.
        mention: Words a refusal's error line must contain.
        outcome: What running the case gave.
        before_work: Whether a refusal must come before any work (see :class:`Case`).

    Returns:
        Clean when there is no traceback, the exit code is expected, the message is one line
        of the right form naming what it should, and nothing was lost; else why not.
    """
    if outcome.timed_out or outcome.code is None:
        return Verdict(False, f"did not return within {outcome.seconds:.0f} s")
    found = _traceback(outcome.stderr)
    if found is not None:
        return Verdict(False, f"traceback: {found}")
    if outcome.code not in expected:
        want = " or ".join(str(code) for code in expected)
        note = f" ({outcome.note})" if outcome.note else ""
        lines = stderr_lines(outcome.stderr)
        last = f"; stderr: {lines[-1][:140]}" if lines and outcome.code != 0 else ""
        return Verdict(False, f"exit {outcome.code}, expected {want}{note}{last}")
    lines = stderr_lines(outcome.stderr)
    wrong = _message(outcome.code, lines, mention)
    if wrong is None and before_work and outcome.code == EXIT_BAD_INPUT:
        wrong = _worked_first(lines, outcome.stdout)
    if wrong is not None:
        return Verdict(False, wrong)
    if outcome.lost:
        return Verdict(False, "; ".join(outcome.lost))
    return Verdict(True, "")
