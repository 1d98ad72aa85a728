"""Run the hostile classes of issue 16 against the real command line and write the tally.

Each case (:mod:`benchmarks.hostile_cases`) is built in a temporary folder from the shipped
and recorded data, then ``python -m toolsmith ...`` runs as a subprocess with a timeout (with
its stdout a dead pipe, or a signal sent once it is under way, where the case says), and
:func:`benchmarks.hostile_judge.judge` says whether the command handled it cleanly. A case that
cannot be built here (no ``../shared/data``, no permission to mount a tmpfs) is skipped with its
reason, never counted clean. Run from the repository root::

    python -m benchmarks.hostile_inputs --out benchmarks/results/hostile_inputs.json [--only CLASS]

It prints a line per case and a table per class, writes the tally (per class: cases, clean,
not clean, skipped; the total and the clean share; a row per case with its command, expected
and actual exit code and why it is not clean) and exits 0: it is a measurement.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import platform
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from benchmarks.hostile_cases import CLASSES, Spec, specs
from benchmarks.hostile_judge import Case, Outcome, exit_code, judge
from benchmarks.hostile_setup import REPO, Fixtures, Skip, alive, descendants, toolsmith_env
from benchmarks.outputs import check_out, write_json

__all__ = ["main", "run_case", "tally"]

DEFAULT_OUT = REPO / "benchmarks" / "results" / "hostile_inputs.json"
SHARED_DATA = (REPO / ".." / "shared" / "data").resolve()
ORPHAN_WAIT_S = 5.0
"""How long a killed or stopped command's workers get to exit after it."""
POLL_S = 0.1


def _kill_all(pids: list[int]) -> None:
    """SIGKILL each of ``pids`` (processes this benchmark started) that still runs."""
    for pid in pids:
        if alive(pid):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)


def _outlived(pids: list[int]) -> list[int]:
    """Wait up to :data:`ORPHAN_WAIT_S` for ``pids`` to exit; return those that still run."""
    deadline = time.monotonic() + ORPHAN_WAIT_S
    while time.monotonic() < deadline:
        left = [pid for pid in pids if alive(pid)]
        if not left:
            return []
        time.sleep(POLL_S)
    return [pid for pid in pids if alive(pid)]


def _start(case: Case, stderr: Any, stdout: Any) -> subprocess.Popen[bytes]:
    """Start ``python -m toolsmith`` for ``case`` in its own session."""
    return subprocess.Popen(
        [sys.executable, "-m", "toolsmith", *case.argv],
        cwd=case.cwd,
        env=toolsmith_env(),
        stdin=subprocess.DEVNULL,
        stdout=stdout,
        stderr=stderr,
        start_new_session=True,
    )


def _send_stop(
    case: Case, process: subprocess.Popen[bytes], outcome: Outcome, started: float
) -> list[int]:
    """Wait until the case's command is under way, send its signal; return its workers then."""
    assert case.stop is not None
    deadline = started + case.stop.wait_s
    while process.poll() is None and time.monotonic() < deadline:
        if case.stop.ready(process.pid):
            break
        time.sleep(POLL_S)
    if process.poll() is not None:
        outcome.note = "it finished before the signal was sent"
        return []
    workers = descendants(process.pid)
    process.send_signal(case.stop.signum)
    return workers


def _wait(case: Case, process: subprocess.Popen[bytes], outcome: Outcome, started: float) -> None:
    """Wait for the command until the case's timeout; kill it and its children past it."""
    try:
        process.wait(timeout=max(0.0, started + case.timeout_s - time.monotonic()))
    except subprocess.TimeoutExpired:
        outcome.timed_out = True
        stragglers = descendants(process.pid)
        process.kill()
        process.wait()
        _kill_all(stragglers)


def run_case(case: Case, logs: Path) -> Outcome:
    """Run ``case``'s command and return what it gave, its checks' findings included.

    Args:
        case: The case.
        logs: A folder for the command's stdout and stderr.

    Returns:
        The outcome (the case's cleanup has run).
    """
    logs.mkdir(parents=True, exist_ok=True)
    outcome = Outcome(code=None, stderr="")
    err_path = logs / "stderr.txt"
    started = time.monotonic()
    try:
        with open(err_path, "wb") as err, open(logs / "stdout.txt", "wb") as out:
            stdout: Any = out
            if case.closed_stdout:
                reader, stdout = os.pipe()
                os.close(reader)
            try:
                process = _start(case, err, stdout)
            finally:
                if case.closed_stdout:
                    os.close(stdout)
            workers = _send_stop(case, process, outcome, started) if case.stop else []
            _wait(case, process, outcome, started)
        outcome.seconds = time.monotonic() - started
        outcome.code = None if outcome.timed_out else exit_code(process.returncode)
        outcome.stderr = err_path.read_bytes().decode("utf-8", errors="replace")
        outcome.stdout = (logs / "stdout.txt").read_bytes().decode("utf-8", errors="replace")
        if case.stop is not None and case.stop.workers:
            left = _outlived(workers)
            if left:
                outcome.lost.append(f"{len(left)} child processes outlived the command ({left})")
                _kill_all(left)
        outcome.lost.extend(found for check in case.checks if (found := check()) is not None)
    finally:
        for cleanup in case.cleanup:
            cleanup()
    return outcome


def _shown(argv: tuple[str, ...], work: Path) -> str:
    """Return the command line with the temporary folder written as ``$TMP``."""
    return "toolsmith " + shlex.join(argv).replace(str(work), "$TMP")


def _row(spec: Spec, status: str, **fields: Any) -> dict[str, Any]:
    """Return the tally's row of a case."""
    return {"class": spec.klass, "case": spec.name, "status": status, **fields}


def run_spec(spec: Spec, fixtures: Fixtures, folder: Path, work: Path) -> dict[str, Any]:
    """Build and run one case; return its row (skipped when it cannot be built here)."""
    folder.mkdir(parents=True, exist_ok=True)
    try:
        case = spec.build(fixtures, folder)
    except Skip as exc:
        return _row(spec, "skipped", why=str(exc))
    outcome = run_case(case, folder.parent / f"{folder.name}.logs")
    verdict = judge(case.expected, case.mention, outcome, case.before_work)
    return _row(
        spec,
        "clean" if verdict.clean else "not clean",
        command=_shown(case.argv, work) + (" > (closed pipe)" if case.closed_stdout else ""),
        expected=list(case.expected),
        got=outcome.code,
        seconds=round(outcome.seconds, 1),
        why=verdict.why,
    )


def tally(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Count the rows per class and in all.

    Args:
        rows: One per case, each with ``class`` and ``status`` (clean, not clean, skipped).

    Returns:
        ``classes`` (class -> cases, clean, not_clean, skipped), ``total`` (the same summed) and
        ``clean_pct`` (clean among the cases that ran, None when none ran).
    """
    classes: dict[str, dict[str, int]] = {}
    for row in rows:
        counts = classes.setdefault(
            row["class"], {"cases": 0, "clean": 0, "not_clean": 0, "skipped": 0}
        )
        counts["cases"] += 1
        counts[row["status"].replace(" ", "_")] += 1
    total = {
        key: sum(c[key] for c in classes.values())
        for key in ("cases", "clean", "not_clean", "skipped")
    }
    ran = total["clean"] + total["not_clean"]
    return {
        "classes": classes,
        "total": total,
        "clean_pct": round(100.0 * total["clean"] / ran, 1) if ran else None,
    }


def _print_table(counts: dict[str, Any]) -> None:
    """Print the per-class table of a tally."""
    print(f"\n{'class':<11} {'cases':>5} {'clean':>5} {'not clean':>9} {'skipped':>7}")
    for klass, c in [*counts["classes"].items(), ("total", counts["total"])]:
        print(f"{klass:<11} {c['cases']:>5} {c['clean']:>5} {c['not_clean']:>9} {c['skipped']:>7}")
    pct = counts["clean_pct"]
    print(f"clean: {'n/a' if pct is None else f'{pct:.1f} %'} of the cases that ran")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.hostile_inputs",
        description="Run the hostile classes of issue 16 against `toolsmith` and write the tally.",
    )
    parser.add_argument(
        "--out", type=Path, default=DEFAULT_OUT, help="tally JSON (default: %(default)s)"
    )
    parser.add_argument(
        "--only",
        action="append",
        choices=CLASSES,
        metavar="CLASS",
        help=f"run only this class (repeatable): {', '.join(CLASSES)}",
    )
    parser.add_argument(
        "--case", metavar="TEXT", help="run only the cases whose name contains TEXT"
    )
    parser.add_argument("--keep", action="store_true", help="keep the temporary folder")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the selected cases, print a line each and the table, and write the tally."""
    parser = _parser()
    args = parser.parse_args(argv)
    check_out(parser, args.out)  # before the cases, not after minutes of them
    chosen = [s for s in specs() if (not args.only or s.klass in args.only)]
    chosen = [s for s in chosen if args.case is None or args.case in s.name]
    shared = SHARED_DATA if SHARED_DATA.is_dir() else None
    work = Path(tempfile.mkdtemp(prefix="hostile-"))
    fixtures = Fixtures(work / "fixtures", shared)
    started = time.monotonic()
    rows = []
    for i, spec in enumerate(chosen, 1):
        row = run_spec(spec, fixtures, work / spec.klass / f"{i:03d}", work)
        rows.append(row)
        seconds = f"{row['seconds']:5.1f}s" if "seconds" in row else "      "
        print(
            f"[{i:3d}/{len(chosen)}] {spec.klass:<9} {row['status']:<9} {seconds} {spec.name}"
            + (f": {row['why']}" if row.get("why") else ""),
            flush=True,
        )
    elapsed = round(time.monotonic() - started, 1)
    counts = tally(rows)
    _print_table(counts)
    print(f"elapsed: {elapsed} s for {len(rows)} cases")
    record = {
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "command": "python -m benchmarks.hostile_inputs "
        + shlex.join(argv if argv is not None else sys.argv[1:]),
        "machine": {
            "python": platform.python_version(),
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
        },
        "shared_data": shared is not None,
        "elapsed_s": elapsed,
        **counts,
        "cases": rows,
    }
    write_json(args.out, record)
    print(f"wrote {args.out}")
    if args.keep:
        print(f"kept {work}")
    else:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
