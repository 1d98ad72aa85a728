"""Rerun the stored benchmark commands and compare their case records with the stored ones.

Each results file under ``benchmarks/results/`` records the command that made it. This
benchmark runs that command again on the current code (with the output, the worker count and,
for ``bench real``, the generated scene sets replaced by temporary ones), then compares every
case record with the stored one, leaving out the wall-clock fields (:data:`WALL_CLOCK_KEYS`).
A layout move or a refactor that changes no behaviour gives identical records.

Run from the repository root with the project's virtual environment::

    .venv/bin/python -m benchmarks.records_unchanged [--results FILE ...] [--per-tool N]

and it writes ``benchmarks/results/records_unchanged.json``.
"""

from __future__ import annotations

import argparse
import json
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from benchmarks.outputs import check_out, write_json

REPO = Path(__file__).resolve().parent.parent
RESULTS = REPO / "benchmarks" / "results"
DEFAULT_OUT = RESULTS / "records_unchanged.json"
DEFAULT_RESULTS = (
    "real_60_sets.json",
    "real_12_sets_all_configs.json",
    "sim_paper_fsh.json",
    "sim_adapt.json",
)
"""The files compared by default: both real-data runs and the two FS+H sweeps."""

RETIRED_SUITES = "worlds/data/suites/"
"""Where the stored sweeps' ``--suite`` pointed before issue 17 retired the fixed-pair suites."""

RETIRED_FOLDER = "worlds/data/suites/retired/"
"""Where the retired suites are kept: a stored sweep of one is rerun on it there."""


def retired_suite(argv: list[str], stored: dict[str, Any]) -> list[str]:
    """Return ``argv`` with a retired suite's ``--suite`` (and ``--memo-from``) moved to
    :data:`RETIRED_FOLDER`.

    A results file measured on a fixed-pair suite names ``worlds/data/suites/<name>``, which now
    holds the open-world rebuild. Its cases name no copy (``-copyN``) and its options no
    ``seeds``; such a run's suite is read from the retired folder, where it was kept unchanged.
    """
    options = stored.get("options") or {}
    if options.get("seeds") is not None or any("-copy" in str(c["case"]) for c in stored["cases"]):
        return argv
    for name in ("--suite", "--memo-from"):
        folder = _option(argv, name) or ""
        if folder.startswith(RETIRED_SUITES) and not folder.startswith(RETIRED_FOLDER):
            argv = _replace(argv, name, RETIRED_FOLDER + folder.removeprefix(RETIRED_SUITES))
    return argv


WALL_CLOCK_KEYS = frozenset({"search_seconds", "seconds", "wall_s", "phases_wall_s"})
"""Case and attempt fields that measure wall-clock time, not behaviour."""


def without_wall_clock(value: Any) -> Any:
    """Return ``value`` (a JSON value) with every wall-clock field removed, at any depth."""
    if isinstance(value, dict):
        return {k: without_wall_clock(v) for k, v in value.items() if k not in WALL_CLOCK_KEYS}
    if isinstance(value, list):
        return [without_wall_clock(v) for v in value]
    return value


def first_difference(stored: Any, now: Any, path: str = "") -> str | None:
    """Return the JSON path of the first place where two values differ, else None."""
    if isinstance(stored, dict) and isinstance(now, dict):
        for key in sorted(set(stored) | set(now)):
            if key not in stored or key not in now:
                return f"{path}.{key} (only in {'stored' if key in stored else 'now'})"
            found = first_difference(stored[key], now[key], f"{path}.{key}")
            if found:
                return found
        return None
    if isinstance(stored, list) and isinstance(now, list):
        if len(stored) != len(now):
            return f"{path} (length {len(stored)} stored, {len(now)} now)"
        for i, (a, b) in enumerate(zip(stored, now, strict=True)):
            found = first_difference(a, b, f"{path}[{i}]")
            if found:
                return found
        return None
    return None if stored == now else f"{path} ({stored!r} stored, {now!r} now)"


def _option(argv: list[str], name: str) -> str | None:
    """Return the value after ``name`` in ``argv``, if present."""
    return argv[argv.index(name) + 1] if name in argv else None


def _replace(argv: list[str], name: str, value: str) -> list[str]:
    """Return ``argv`` with the value of ``name`` set to ``value`` (appended when absent)."""
    if name in argv:
        i = argv.index(name)
        return [*argv[: i + 1], value, *argv[i + 2 :]]
    return [*argv, name, value]


def _toolsmith(argv: list[str]) -> None:
    """Run ``toolsmith ARGV`` in a fresh interpreter from the repository root."""
    done = subprocess.run(
        [sys.executable, "-m", "toolsmith", *argv], cwd=REPO, capture_output=True, text=True
    )
    if done.returncode != 0:
        raise SystemExit(f"toolsmith {shlex.join(argv)} failed:\n{done.stderr[-2000:]}")


SETS_PER_TOOL = 10
"""``bench sets --per-tool`` of the stored runs' scene sets (the README's command, seed 0)."""


def _sets_for(stored: dict[str, Any], argv: list[str], folder: Path) -> list[str]:
    """Generate the ``bench real`` scene sets again and keep the stored run's cases.

    The stored command names a temporary folder of sets drawn by ``bench sets --per-tool 10
    --seed 0`` (the 12-set run took the first two of each tool of those); the same draw is made
    again and only the sets the stored records name are kept.
    """
    scores = _option(argv, "--scores") or "../shared/data/robogyver/scores"
    drawn, sets = folder / "drawn", folder / "sets"
    seeded = ["--per-tool", str(SETS_PER_TOOL), "--seed", "0"]
    _toolsmith(["bench", "sets", "--scores", scores, "--out", str(drawn), *seeded])
    wanted = {c["case"] for c in stored["cases"]}
    for path in sorted(drawn.rglob("*.json")):
        if path.stem in wanted:
            target = sets / path.relative_to(drawn)
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(path, target)
    return _replace(argv, "--sets", str(sets))


def rerun(name: str, jobs: int, per_tool: int | None) -> dict[str, Any]:
    """Rerun one stored results file's command and compare its case records.

    Returns:
        The comparison: command, cases compared, identical, differing (with the first
        difference of each), missing, extra, and the wall time.
    """
    stored = json.loads((RESULTS / name).read_text(encoding="utf-8"))
    argv = shlex.split(stored["command"])[1:]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "now.json"
        argv = _replace(_replace(argv, "--out", str(out)), "--jobs", str(jobs))
        if argv[:2] == ["bench", "real"]:
            argv = _sets_for(stored, argv, Path(tmp))
        elif per_tool is not None:
            argv = _replace(argv, "--per-tool", str(per_tool))
        argv = retired_suite(argv, stored)
        started = time.perf_counter()
        _toolsmith(argv)
        seconds = time.perf_counter() - started
        now = json.loads(out.read_text(encoding="utf-8"))
    cases = stored["cases"]
    if per_tool is not None and argv[:2] == ["bench", "sim"]:
        # Only the first scenes of each tool ran: compare those.
        ran = {c["case"] for c in now["cases"]}
        cases = [c for c in cases if c["case"] in ran]
    return compare(cases, now["cases"]) | {
        "file": name,
        "command": "toolsmith " + shlex.join(argv),
        "seconds": round(seconds, 1),
    }


def compare(stored: list[dict[str, Any]], now: list[dict[str, Any]]) -> dict[str, Any]:
    """Compare case records by (case, config): identical, differing, missing and extra."""
    old = {(c["case"], c["config"]): without_wall_clock(c) for c in stored}
    new = {(c["case"], c["config"]): without_wall_clock(c) for c in now}
    differing = {}
    for key in sorted(set(old) & set(new)):
        found = first_difference(old[key], new[key])
        if found:
            differing[f"{key[0]} {key[1]}"] = found
    return {
        "compared": len(set(old) & set(new)),
        "identical": len(set(old) & set(new)) - len(differing),
        "differing": differing,
        "missing_now": sorted(f"{c} {k}" for c, k in set(old) - set(new)),
        "extra_now": sorted(f"{c} {k}" for c, k in set(new) - set(old)),
    }


def main(argv: list[str] | None = None) -> int:
    """Rerun the stored commands, print a line per file and write the results file."""
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("--results", nargs="+", default=list(DEFAULT_RESULTS),
                        help="results files (names under benchmarks/results)")  # fmt: skip
    parser.add_argument("--jobs", type=int, default=2, help="worker processes of each rerun")
    parser.add_argument("--per-tool", type=int, default=None,
                        help="bench sim: rerun only the first N scenes of each tool")  # fmt: skip
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="results file")
    args = parser.parse_args(argv)
    check_out(parser, args.out)
    if not args.out.parent.is_dir():
        parser.error(f"--out: {args.out.parent}: no such folder")
    files = []
    for name in args.results:
        result = rerun(name, args.jobs, args.per_tool)
        files.append(result)
        print(f"{name}: {result['identical']}/{result['compared']} identical, "
              f"{len(result['missing_now'])} missing, {result['seconds']} s")  # fmt: skip
    commit = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True, check=False
    ).stdout.strip()
    record = {
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "commit": commit or None,
        "command": "python -m benchmarks.records_unchanged " + shlex.join(argv or sys.argv[1:]),
        "wall_clock_keys_left_out": sorted(WALL_CLOCK_KEYS),
        "all_identical": all(
            f["identical"] == f["compared"] and not f["missing_now"] for f in files
        ),
        "files": files,
    }
    write_json(args.out, record, indent=1)
    print(f"wrote {args.out}: all identical: {record['all_identical']}")
    return 0 if record["all_identical"] else 1


if __name__ == "__main__":
    sys.exit(main())
