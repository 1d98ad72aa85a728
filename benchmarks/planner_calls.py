"""The planner calls ``benchmarks.planner_speed`` times: one process per call, killed at a limit.

Each planner (``toolsmith plan``, pyperplan, Fast Downward) runs as a whole process on one of the
paper's six real tasks, so every time includes start-up, parsing and grounding; the counts
(expansions, plan length) are read from the planner's own output.
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from toolsmith.planner.benchmark import task_files

REPO = Path(__file__).resolve().parent.parent
DATA = REPO.parent / "shared" / "data" / "robogyver"
PDDL = DATA / "pddl"
BIN = Path(sys.executable).parent


TASKS: dict[str, tuple[str, str]] = {
    "hit": ("assembly", "hit"),
    "screw": ("assembly", "screw"),
    "flip": ("cooking", "flip"),
    "scoop": ("cooking", "scoop"),
    "rake": ("cleaning", "rake"),
    "squeegee": ("cleaning", "squeegee"),
}
"""Benchmark task -> (domain folder, tool folder) under the PDDL root."""

BLIND_LIMIT_S = 60.0
CALL_LIMIT_S = 300.0


@dataclass(frozen=True)
class Run:
    """One finished (or killed) process.

    Attributes:
        seconds: Whole-process wall time.
        returncode: Exit status, or ``None`` when it was killed at the time limit.
        output: Standard output and standard error.
        stdout: Standard output alone.

    """

    seconds: float
    returncode: int | None
    output: str
    stdout: str

    @property
    def timed_out(self) -> bool:
        """Whether the process was killed at its time limit."""
        return self.returncode is None


@dataclass(frozen=True)
class Bench:
    """Where and how the measured processes run.

    Attributes:
        workdir: Scratch folder (copies of tasks, planner outputs, scene sets).
        driver: Fast Downward's ``fast-downward.py``.
        env: Environment of every measured process.

    """

    workdir: Path
    driver: Path
    env: Mapping[str, str]


def child_environment(pycache: Path) -> dict[str, str]:
    """Return this environment with Python bytecode cached under ``pycache``.

    Every planner here is Python (the Fast Downward driver and translator too). Compiled
    bytecode is cached outside the source trees so that no planner pays for compiling its
    sources on each call, whatever ``PYTHONDONTWRITEBYTECODE`` says, and the project's folders
    get no ``__pycache__``.
    """
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env["PYTHONPYCACHEPREFIX"] = str(pycache)
    return env


@dataclass(frozen=True)
class CpuMark:
    """A reading of the machine's busy CPU time and of this process tree's own CPU time."""

    wall_s: float
    busy_s: float
    own_s: float

    @staticmethod
    def now() -> CpuMark:
        """Read the clocks (``/proc/stat``; zero busy time where it does not exist)."""
        busy = 0.0
        stat = Path("/proc/stat")
        if stat.is_file():
            fields = [int(x) for x in stat.read_text(encoding="utf-8").split()[1:9]]
            # user nice system idle iowait irq softirq steal: all but idle and iowait
            busy = (sum(fields) - fields[3] - fields[4]) / os.sysconf("SC_CLK_TCK")
        own = 0.0
        for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN):
            usage = resource.getrusage(who)
            own += usage.ru_utime + usage.ru_stime
        return CpuMark(time.perf_counter(), busy, own)

    def others_since(self, start: CpuMark) -> float:
        """Return the mean number of cores other processes kept busy since ``start``."""
        wall = self.wall_s - start.wall_s
        other = (self.busy_s - start.busy_s) - (self.own_s - start.own_s)
        return round(max(other, 0.0) / wall, 3) if wall > 0 else 0.0


def run_process(
    cmd: Sequence[str], cwd: Path, env: Mapping[str, str], limit_s: float = CALL_LIMIT_S
) -> Run:
    """Run ``cmd`` in ``cwd`` and time it; kill its process group at ``limit_s``."""
    start = time.perf_counter()
    proc = subprocess.Popen(
        list(cmd),
        cwd=cwd,
        env=dict(env),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        out, err = proc.communicate(timeout=limit_s)
    except subprocess.TimeoutExpired:
        # The Fast Downward driver starts child processes; kill the whole group.
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        return Run(time.perf_counter() - start, None, out + err, out)
    return Run(time.perf_counter() - start, proc.returncode, out + err, out)


def search_number(pattern: str, text: str) -> int | None:
    """Return the integer captured by ``pattern`` in ``text`` (last match), or ``None``."""
    found = re.findall(pattern, text)
    return int(found[-1]) if found else None


def task_paths(name: str) -> tuple[Path, Path]:
    """Return the domain and problem files of benchmark task ``name`` (the planner's layout)."""
    domain, tool = TASKS[name]
    return task_files(PDDL, domain, tool)


def pyperplan_once(name: str, heuristic: str, bench: Bench, limit_s: float) -> dict[str, Any]:
    """Run pyperplan A* with ``heuristic`` on a copy of the task (it writes a ``.soln`` file)."""
    domain, problem = task_paths(name)
    folder = bench.workdir / f"pyperplan-{name}"
    folder.mkdir(exist_ok=True)
    for source in (domain, problem):
        shutil.copy(source, folder / source.name)
    cmd = [str(BIN / "pyperplan"), "-s", "astar", "-H", heuristic, "domain.pddl", "task01.pddl"]
    run = run_process(cmd, folder, bench.env, limit_s)
    return {
        "seconds": round(run.seconds, 6),
        "timed_out": run.timed_out,
        "returncode": run.returncode,
        "expansions": search_number(r"(\d+) Nodes expanded", run.output),
        "plan_length": search_number(r"Plan length: (\d+)", run.output),
    }


def toolsmith_once(name: str, heuristic: str, bench: Bench) -> dict[str, Any]:
    """Run ``toolsmith plan`` with A* and ``heuristic``, no feature score, and read its JSON."""
    domain, problem = task_paths(name)
    cmd = [str(BIN / "toolsmith"), "plan", str(domain), str(problem)]
    cmd += ["--search", "astar", "--heuristic", heuristic, "--json"]
    if heuristic == "blind":
        cmd += ["--time-limit", str(BLIND_LIMIT_S)]
    run = run_process(cmd, REPO, bench.env)
    record: dict[str, Any] = {"seconds": round(run.seconds, 6), "returncode": run.returncode}
    try:
        report = json.loads(run.stdout)
    except json.JSONDecodeError:
        record.update(status="error", error=run.output[-500:])
        return record
    plan = report.get("plan")
    record.update(
        status=report["status"],
        expanded=report["expanded"],
        search_seconds=report["seconds"],
        plan_length=len(plan) if plan is not None else None,
    )
    return record


def fast_downward_driver() -> Path:
    """Return up-fast-downward's ``fast-downward.py`` driver (without importing the package).

    Raises:
        SystemExit: The package or its driver is missing.

    """
    spec = importlib.util.find_spec("up_fast_downward")
    if spec is None or spec.origin is None:
        sys.exit("planner.py: up-fast-downward is not installed (pip install -e '.[bench]')")
    driver = Path(spec.origin).parent / "downward" / "fast-downward.py"
    if not driver.is_file():
        sys.exit(f"planner.py: Fast Downward driver not found at {driver}")
    return driver


def fast_downward_once(name: str, bench: Bench) -> dict[str, Any]:
    """Run Fast Downward (translate + search, A* + LM-cut) end to end in its own folder."""
    domain, problem = task_paths(name)
    folder = bench.workdir / f"downward-{name}"
    folder.mkdir(exist_ok=True)
    cmd = [sys.executable, str(bench.driver), str(domain), str(problem)]
    run = run_process([*cmd, "--search", "astar(lmcut())"], folder, bench.env)
    return {
        "seconds": round(run.seconds, 6),
        "returncode": run.returncode,
        "expansions": search_number(r"Expanded (\d+) state\(s\)", run.output),
        "plan_length": search_number(r"Plan length: (\d+) step\(s\)", run.output),
    }
