"""Benchmark toolsmith's planner against pyperplan 2.1 and Fast Downward on the real tasks.

Run from the repository root with the project's virtual environment::

    .venv/bin/python -m benchmarks.planner_speed [--quick] [--out benchmarks/results/planner.json]

Every measurement is taken in one run, sequentially, so the ratios compare numbers taken under
the same load. Whole-process wall times are medians over repeated calls; the repeats of the
different planners are interleaved so that a burst of background load hits all of them alike.
Pyperplan's A* + LM-cut runs once per task with a 90 s limit (it times out on several
tasks), and the pyperplan A* + landmark baseline, at 0.3-7 s a call, is repeated at most three
times to keep a full run near ten minutes. Every planner's Python bytecode is cached in the
scratch folder (and warmed by one untimed call) so that no call pays for compiling sources.
Other processes' CPU use is recorded per phase, since it inflates every absolute time.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import importlib.util
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from datetime import UTC, datetime
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from benchmarks.outputs import check_out, write_json, write_text
from benchmarks.planner_calls import (
    BIN,
    CALL_LIMIT_S,
    DATA,
    PDDL,
    REPO,
    TASKS,
    Bench,
    CpuMark,
    child_environment,
    fast_downward_driver,
    fast_downward_once,
    pyperplan_once,
    run_process,
    task_paths,
    toolsmith_once,
)
from benchmarks.planner_report import ADMISSIBLE, fastest_optimal, markdown, median, targets

if TYPE_CHECKING:
    from toolsmith.planner.case_record import CaseRecord

SCORES = DATA / "scores"
T = TypeVar("T")

PYPERPLAN_LMCUT_LIMIT_S = 90.0
PYPERPLAN_MAX_REPEATS = 3
SETS_PER_TOOL = 10
SETS_SEED = 0
BENCH_JOBS = 2


def summarize_runs(runs: list[dict[str, Any]], count_key: str) -> dict[str, Any]:
    """Return the median time, the counts of every run and the plan length of repeated calls."""
    counts = [r.get(count_key) for r in runs]
    lengths = {r.get("plan_length") for r in runs}
    return {
        "median_seconds": median([r["seconds"] for r in runs]),
        "seconds": [r["seconds"] for r in runs],
        count_key: counts,
        "plan_length": lengths.pop() if len(lengths) == 1 else sorted(lengths, key=str),
        "status": sorted({str(r.get("status", r.get("returncode"))) for r in runs}),
        **(
            {"median_search_seconds": median([r["search_seconds"] for r in runs])}
            if all("search_seconds" in r for r in runs)
            else {}
        ),
    }


def measure_task(name: str, repeats: int, bench: Bench) -> dict[str, Any]:
    """Time pyperplan, every admissible toolsmith configuration and Fast Downward on one task."""
    pyper: list[dict[str, Any]] = []
    tool: dict[str, list[dict[str, Any]]] = {h: [] for h in ADMISSIBLE}
    downward: list[dict[str, Any]] = []
    for rep in range(repeats):
        if rep < PYPERPLAN_MAX_REPEATS:
            pyper.append(pyperplan_once(name, "landmark", bench, CALL_LIMIT_S))
        for heuristic in ADMISSIBLE:
            tool[heuristic].append(toolsmith_once(name, heuristic, bench))
        downward.append(fast_downward_once(name, bench))
    pyper_summary = summarize_runs(pyper, "expansions")
    pyper_summary["median_expansions"] = median([r["expansions"] or 0 for r in pyper])
    record: dict[str, Any] = {
        "domain": str(task_paths(name)[0].relative_to(DATA)),
        "problem": str(task_paths(name)[1].relative_to(DATA)),
        "pyperplan_landmark": pyper_summary,
        "toolsmith": {h: summarize_runs(runs, "expanded") for h, runs in tool.items()},
        "fast_downward": summarize_runs(downward, "expansions"),
    }
    lm = record["toolsmith"]["lmcount"]
    lm["expansions_pyperplan_count"] = [e + 1 for e in lm["expanded"] if e is not None]
    return record


def warm_up(bench: Bench) -> None:
    """Run each planner once, untimed, so its bytecode is cached before the timed calls."""
    pyperplan_once("scoop", "landmark", bench, CALL_LIMIT_S)
    toolsmith_once("scoop", "lmcount", bench)
    fast_downward_once("scoop", bench)


def startup_cost(repeats: int, bench: Bench) -> dict[str, float]:
    """Return the median wall time of starting the interpreter and the ``toolsmith`` CLI.

    ``toolsmith_help_nowrite_s`` runs in the caller's environment with bytecode writing off:
    the project's sources are compiled on every call unless their ``__pycache__`` exists
    (the standard library and installed packages keep their installed bytecode).
    """
    cold = {k: v for k, v in os.environ.items() if k != "PYTHONPYCACHEPREFIX"}
    cold["PYTHONDONTWRITEBYTECODE"] = "1"
    help_cmd = [str(BIN / "toolsmith"), "--help"]
    commands = {
        "python_s": ([sys.executable, "-c", "pass"], bench.env),
        "toolsmith_help_s": (help_cmd, bench.env),
        "toolsmith_help_nowrite_s": (help_cmd, cold),
    }
    return {
        key: median([run_process(cmd, REPO, env).seconds for _ in range(repeats)])
        for key, (cmd, env) in commands.items()
    }


def pyperplan_lmcut(names: Sequence[str], bench: Bench) -> dict[str, dict[str, Any]]:
    """Run pyperplan A* + LM-cut once per task with its 90 s limit."""
    out = {}
    for name in names:
        run = pyperplan_once(name, "lmcut", bench, PYPERPLAN_LMCUT_LIMIT_S)
        run["limit_s"] = PYPERPLAN_LMCUT_LIMIT_S
        out[name] = run
    return out


def _attempt_stats(records: list[CaseRecord]) -> dict[str, Any]:
    """Return the mean search seconds of first and later attempts over case records."""
    first = [r.attempts[0].seconds for r in records if r.attempts]
    later = [a.seconds for r in records for a in r.attempts[1:]]
    return {
        "cases": len(records),
        "success": sum(r.success for r in records),
        "mean_failed_attempts": round(statistics.fmean(r.failed_attempts for r in records), 3),
        "mean_first_attempt_s": round(statistics.fmean(first), 6) if first else None,
        "mean_later_attempt_s": round(statistics.fmean(later), 6) if later else None,
        "later_attempts": len(later),
    }


def replanning_cost() -> dict[str, Any]:
    """Run the fs+h attempt loop in-process on 60 generated scene sets and time the attempts.

    The six tasks are grounded first, outside the case timings.
    """
    from toolsmith.planner.benchmark import BenchmarkOptions, TaskCache, run_case
    from toolsmith.planner.scene_sets import generate_scene_sets
    from toolsmith.planner.score_table import TableScoreSource

    scores = TableScoreSource(SCORES)
    scenes = generate_scene_sets(scores, per_tool=SETS_PER_TOOL, seed=SETS_SEED)
    options = BenchmarkOptions(PDDL, SCORES, ("fs+h",))
    cache = TaskCache(PDDL)
    start = time.perf_counter()
    for domain, tool in TASKS.values():
        cache.task(domain, tool)
    ground_s = time.perf_counter() - start
    records, walls = [], []
    for scene in scenes:
        start = time.perf_counter()
        records.append(run_case(scene, "fs+h", options, cache, scores))
        walls.append(time.perf_counter() - start)
    return {
        **_attempt_stats(records),
        "grounding_s": round(ground_s, 3),
        "total_search_s": round(sum(r.search_seconds for r in records), 3),
        "total_case_wall_s": round(sum(walls), 3),
        "per_tool": {t: _attempt_stats([r for r in records if r.tool == t]) for t in TASKS},
    }


def _count_successes(path: Path) -> int | None:
    """Return the successful cases in a ``bench real`` results file, if its layout is known."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    cases = data.get("cases", data.get("records")) if isinstance(data, dict) else data
    if not isinstance(cases, list):
        return None
    return sum(bool(c.get("success")) for c in cases if isinstance(c, dict))


def bench_cli(bench: Bench) -> dict[str, Any]:
    """Time ``toolsmith bench real`` (fs+h, 60 sets, --jobs 2) as a whole process.

    Returns:
        The timing, or ``{"available": False, ...}`` with the error when the CLI fails.

    """
    sets = bench.workdir / "sets"
    toolsmith = str(BIN / "toolsmith")
    make = [toolsmith, "bench", "sets", "--scores", str(SCORES), "--out", str(sets)]
    make += ["--per-tool", str(SETS_PER_TOOL), "--seed", str(SETS_SEED)]
    made = run_process(make, REPO, bench.env)
    if made.returncode != 0:
        return {"available": False, "step": "bench sets", "error": made.output[-600:]}
    out = sets / "out.json"
    real = [toolsmith, "bench", "real", "--sets", str(sets), "--pddl", str(PDDL)]
    real += ["--scores", str(SCORES), "--config", "fs+h", "--jobs", str(BENCH_JOBS)]
    run = run_process([*real, "--out", str(out)], REPO, bench.env, 600.0)
    if run.returncode != 0:
        return {"available": False, "step": "bench real", "error": run.output[-600:]}
    return {
        "available": True,
        "jobs": BENCH_JOBS,
        "timed": "cli: toolsmith bench real (whole process)",
        "seconds": round(run.seconds, 3),
        "success": _count_successes(out),
    }


def bench_library(bench: Bench) -> dict[str, Any]:
    """Time ``planner.benchmark.run_benchmark`` in-process (fs+h, 60 sets, jobs=2)."""
    from toolsmith.planner.benchmark import BenchmarkOptions, run_benchmark
    from toolsmith.planner.scene_sets import find_scene_sets, generate_scene_sets, write_scene_set
    from toolsmith.planner.score_table import TableScoreSource
    from toolsmith.worlds.files import write_atomic
    from toolsmith.worlds.worker_pool import worker_pool

    folder = bench.workdir / "library-sets"
    for scene in generate_scene_sets(TableScoreSource(SCORES), SETS_PER_TOOL, SETS_SEED):
        write_scene_set(scene, folder, write_atomic)
    scenes = find_scene_sets(folder)
    options = BenchmarkOptions(PDDL, SCORES, ("fs+h",))
    start = time.perf_counter()
    records = run_benchmark(scenes, options, jobs=BENCH_JOBS, pool=worker_pool)
    seconds = time.perf_counter() - start
    return {
        "available": True,
        "jobs": BENCH_JOBS,
        "timed": "library: planner.benchmark.run_benchmark(jobs=2) in-process",
        "seconds": round(seconds, 3),
        "cases": len(records),
        "success": sum(r.success for r in records),
    }


def bench_real(bench: Bench) -> dict[str, Any]:
    """Time the 60-set fs+h benchmark through the CLI, or the library when the CLI fails."""
    cli = bench_cli(bench)
    if cli["available"]:
        return cli
    result = bench_library(bench)
    result["cli_failure"] = cli
    return result


def _git(*args: str) -> str:
    """Return the standard output of a git command in the repository ("" if git fails)."""
    return subprocess.run(
        ["git", *args], cwd=REPO, capture_output=True, text=True, check=False
    ).stdout


def machine_info() -> dict[str, Any]:
    """Return the machine, interpreter, package versions and project commit."""
    cpu = platform.processor() or "unknown CPU"
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        models = re.findall(r"model name\s*:\s*(.+)", cpuinfo.read_text(encoding="utf-8"))
        cpu = models[0].strip() if models else cpu
    commit = _git("rev-parse", "HEAD").strip()
    changed = [line[3:] for line in _git("status", "--porcelain").splitlines()]
    return {
        "nproc": os.cpu_count(),
        "cpu": cpu,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "load_average_start": [round(x, 2) for x in os.getloadavg()],
        "caller_pythondontwritebytecode": os.environ.get("PYTHONDONTWRITEBYTECODE"),
        "project_pycache_present": any(
            (REPO / package / "__pycache__").is_dir() for package in ("planner", "executive")
        ),
        "pyperplan": importlib.metadata.version("pyperplan"),
        "up_fast_downward": importlib.metadata.version("up-fast-downward"),
        "toolsmith_commit": commit or None,
        "toolsmith_uncommitted_paths": changed,
    }


def check_inputs() -> Path:
    """Exit with a clear message if the data or a planner is missing; return the FD driver."""
    for path in (PDDL, SCORES):
        if not path.is_dir():
            sys.exit(
                f"planner.py: data folder {path} not found; the benchmark needs the recorded "
                "RoboGyver data in ../shared/data/robogyver (pddl/ and scores/)"
            )
    for name in TASKS:
        for path in task_paths(name):
            if not path.is_file():
                sys.exit(f"planner.py: task file {path} not found")
    for tool in ("toolsmith", "pyperplan"):
        if not (BIN / tool).is_file():
            sys.exit(f"planner.py: {BIN / tool} not found; run with the project's .venv/bin/python")
    return fast_downward_driver()


def _phase(label: str, work: Callable[[], T], background: dict[str, float]) -> T:
    """Run one phase of the benchmark, noting the cores other processes used meanwhile."""
    print(f"[planner.py] {label}", file=sys.stderr)
    start = CpuMark.now()
    result = work()
    background[label] = CpuMark.now().others_since(start)
    return result


def run_all(repeats: int, quick: bool, bench: Bench) -> dict[str, Any]:
    """Take every measurement, sequentially, and return the results record."""
    background: dict[str, float] = {}
    start = CpuMark.now()
    warm_up(bench)
    startup = _phase("startup", lambda: startup_cost(repeats, bench), background)
    tasks = {}
    for name in TASKS:
        tasks[name] = _phase(name, partial(measure_task, name, repeats, bench), background)
    best = fastest_optimal(tasks)
    lmcut: dict[str, Any] = {}
    if not quick:
        lmcut = _phase("pyperplan lmcut", lambda: pyperplan_lmcut(list(TASKS), bench), background)
    replan = _phase("replanning", replanning_cost, background)
    whole = _phase("bench real", lambda: bench_real(bench), background)
    background["whole run"] = CpuMark.now().others_since(start)
    return {
        "background_cores": background,
        "startup": startup,
        "tasks": tasks,
        "fastest_optimal": best,
        "pyperplan_lmcut": lmcut,
        "replanning": replan,
        "bench_real": whole,
        "targets": targets(tasks, best, replan, whole),
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark, write the JSON and Markdown results, and print the Markdown."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2 repeats, no pyperplan LM-cut")
    parser.add_argument("--repeats", type=int, default=None, help="calls per timing (default 5)")
    parser.add_argument("--out", type=Path, default=REPO / "benchmarks/results/planner.json")
    args = parser.parse_args(argv)
    check_out(parser, args.out)
    check_out(parser, args.out.with_suffix(".md"), "--out (its Markdown)")
    repeats = args.repeats or (2 if args.quick else 5)
    driver = check_inputs()
    machine = machine_info()
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="toolsmith-bench-") as tmp:
        workdir = Path(tmp)
        bench = Bench(workdir, driver, child_environment(workdir / "pycache"))
        measured = run_all(repeats, args.quick, bench)
    machine["load_average_end"] = [round(x, 2) for x in os.getloadavg()]
    result = {
        "machine": machine,
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "quick": args.quick,
        "repeats": {
            "toolsmith_and_fast_downward": repeats,
            "pyperplan_landmark": min(repeats, PYPERPLAN_MAX_REPEATS),
            "pyperplan_lmcut": 0 if args.quick else 1,
            "pyperplan_lmcut_limit_s": PYPERPLAN_LMCUT_LIMIT_S,
        },
        **measured,
        "total_runtime_s": round(time.perf_counter() - start, 1),
    }
    write_json(args.out, result, indent=1)
    text = markdown(result)
    write_text(args.out.with_suffix(".md"), text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
