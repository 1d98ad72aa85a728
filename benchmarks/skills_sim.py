"""Benchmark the simulated skills: wall time of scan, join and use in DIRECT mode per tool.

Run from the repository root with the project's virtual environment::

    .venv/bin/python -m benchmarks.skills_sim [--repeats 3] [--out benchmarks/results/sim.json]

For each built-in scenario (one per tool) the intended construction is used: a fresh world
scans the action part with the spectrometer, and another fresh world joins the two parts and
uses the tool on the task's prop. Wall-clock and simulated time are taken from the skills'
results (``SkillResult.duration_s`` and ``sim_time_s``, which include planning); the world's
construction is timed apart. The physics is deterministic, so repeats differ only in wall time:
the median of the repeats is reported. Targets (issue 3): a join plus use under 10 s of wall
time, and a real-time factor (simulated / wall time) of at least 5.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from benchmarks.outputs import check_out, write_json
from toolsmith.manipulation.skills import JoinSkill, ScanSkill, SkillContext, UseSkill, run_skill
from toolsmith.manipulation.skills.results import SkillResult
from toolsmith.manipulation.skills.scan import true_scan_target
from toolsmith.worlds.scenario import builtin_scenarios, load_scenario
from toolsmith.worlds.spectrometer import Spectrometer
from toolsmith.worlds.world import World

REPO = Path(__file__).resolve().parent.parent

JOIN_USE_WALL_TARGET_S = 10.0
REAL_TIME_FACTOR_TARGET = 5.0
DEFAULT_OUT = REPO / "benchmarks" / "results" / "sim.json"


def _timed(result: SkillResult) -> dict[str, Any]:
    """The numbers of one skill run."""
    return {
        "success": result.success,
        "reason": result.reason,
        "wall_s": round(result.duration_s, 3),
        "sim_s": round(result.sim_time_s, 3),
        "real_time_factor": round(result.real_time_factor, 2),
        "measured": {k: round(v, 4) for k, v in result.measured.items()},
    }


def _once(name: str) -> dict[str, Any]:
    """Scan, then join and use, in fresh worlds of scenario ``name``."""
    scenario = load_scenario(name)
    assert scenario.truth is not None
    part, handle = scenario.truth.action_part, scenario.truth.handle
    with World.create(scenario) as world:
        ctx = SkillContext.from_world(world, spectrometer=Spectrometer(seed=scenario.seed))
        scan = run_skill(ScanSkill(ctx, part, true_scan_target(ctx, part)))
    started = time.perf_counter()
    with World.create(scenario) as world:
        build_s = time.perf_counter() - started
        ctx = SkillContext.from_world(world)
        join = run_skill(JoinSkill(ctx, part, handle))
        use = run_skill(UseSkill(ctx, join.tool, scenario.task.tool)) if join.success else None
    wall = join.duration_s + (use.duration_s if use else 0.0)
    sim = join.sim_time_s + (use.sim_time_s if use else 0.0)
    return {
        "scenario": name,
        "task": scenario.task.tool,
        "action_part": part,
        "handle": handle,
        "world_build_s": round(build_s, 3),
        "scan": _timed(scan),
        "join": _timed(join),
        "use": _timed(use) if use else None,
        "join_plus_use": {
            "success": bool(use and use.success),
            "wall_s": round(wall, 3),
            "sim_s": round(sim, 3),
            "real_time_factor": round(sim / wall, 2) if wall > 0 else 0.0,
        },
    }


def _median_run(name: str, repeats: int) -> dict[str, Any]:
    """Repeat a scenario and keep the run with the median join-plus-use wall time."""
    runs = [_once(name) for _ in range(repeats)]
    runs.sort(key=lambda run: run["join_plus_use"]["wall_s"])
    chosen = runs[len(runs) // 2]
    walls = [run["join_plus_use"]["wall_s"] for run in runs]
    chosen["join_plus_use"]["wall_s_all"] = walls
    chosen["join_plus_use"]["meets_wall_target"] = chosen["join_plus_use"]["wall_s"] < (
        JOIN_USE_WALL_TARGET_S
    )
    rtf = chosen["join_plus_use"]["real_time_factor"]
    chosen["join_plus_use"]["meets_rtf_target"] = rtf >= REAL_TIME_FACTOR_TARGET
    return chosen


def _summary(tools: list[dict[str, Any]]) -> dict[str, Any]:
    sims = sum(t["join_plus_use"]["sim_s"] for t in tools)
    walls = sum(t["join_plus_use"]["wall_s"] for t in tools)
    return {
        "all_tools_work": all(t["join_plus_use"]["success"] for t in tools),
        "max_join_plus_use_wall_s": max(t["join_plus_use"]["wall_s"] for t in tools),
        "min_real_time_factor": min(t["join_plus_use"]["real_time_factor"] for t in tools),
        "overall_real_time_factor": round(sims / walls, 2),
        "median_real_time_factor": statistics.median(
            t["join_plus_use"]["real_time_factor"] for t in tools
        ),
    }


def _table(tools: list[dict[str, Any]]) -> str:
    """A plain-text table of the results."""
    head = (
        f"{'task':<9} {'scan s':>7} {'join s':>7} {'use s':>7} {'j+u wall':>9} "
        f"{'j+u sim':>8} {'RTF':>5}  outcome"
    )
    lines = [head, "-" * len(head)]
    for t in tools:
        ju, use = t["join_plus_use"], t["use"] or {}
        lines.append(
            f"{t['task']:<9} {t['scan']['wall_s']:>7.2f} {t['join']['wall_s']:>7.2f} "
            f"{use.get('wall_s', 0.0):>7.2f} {ju['wall_s']:>9.2f} {ju['sim_s']:>8.2f} "
            f"{ju['real_time_factor']:>5.1f}  {'works' if ju['success'] else 'FAILS'}"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark, print a table and write the JSON results."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="runs per tool (median kept)")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="results file")
    args = parser.parse_args(argv)
    check_out(parser, args.out)
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")
    tools = [_median_run(name, args.repeats) for name in builtin_scenarios()]
    report = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "load_average_1min": os.getloadavg()[0],
        },
        "repeats": args.repeats,
        "targets": {
            "join_plus_use_wall_s": JOIN_USE_WALL_TARGET_S,
            "real_time_factor": REAL_TIME_FACTOR_TARGET,
        },
        "tools": tools,
        "summary": _summary(tools),
    }
    write_json(args.out, report, indent=1)
    print(_table(tools))
    print(json.dumps(report["summary"]))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
