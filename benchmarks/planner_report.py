"""Targets and the Markdown summary of ``benchmarks/planner_speed.py``'s results.

Kept apart from the measuring script so each stays a readable size; nothing here runs a
planner. Every function takes the results record (or part of it) that the script builds.
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from typing import Any

ADMISSIBLE = ("blind", "hmax", "lmcount", "lmcut")
"""Toolsmith's admissible heuristics, each run under A*."""

TARGET_SPEEDUP = 5.0
TARGET_OPTIMAL_S = 0.4
TARGET_LATER_ATTEMPT_S = 0.1
TARGET_BENCH_S = 120.0
BUSY_CORES = 0.25
"""Background load (cores kept busy by other processes) above which the summary warns."""


def median(values: Sequence[float]) -> float:
    """Return the median of ``values``, rounded to the microsecond."""
    return round(statistics.median(values), 6)


def fastest_optimal(tasks: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Find the fastest optimal toolsmith configuration per task and over all tasks.

    A configuration is optimal on a task when it solves it with Fast Downward's (optimal) plan
    length. Over all tasks the winner is the configuration, optimal everywhere, with the lowest
    maximum median time.

    """
    optimal: dict[str, dict[str, float]] = {}
    for name, record in tasks.items():
        best = record["fast_downward"]["plan_length"]
        optimal[name] = {
            h: r["median_seconds"]
            for h, r in record["toolsmith"].items()
            if r["status"] == ["solved"] and r["plan_length"] == best
        }
        record["optimal_configs"] = sorted(optimal[name])
        times = optimal[name]
        record["fastest_optimal"] = min(times, key=lambda h: times[h], default=None)
    everywhere = [h for h in ADMISSIBLE if all(h in o for o in optimal.values())]
    worst = {h: max(o[h] for o in optimal.values()) for h in everywhere}
    overall = min(worst, key=lambda h: worst[h], default=None)
    return {
        "per_task": {n: tasks[n]["fastest_optimal"] for n in tasks},
        "overall": overall,
        "overall_max_seconds": worst.get(overall) if overall else None,
        "max_seconds_by_config": worst,
        "non_optimal": {
            n: sorted(set(ADMISSIBLE) - set(o)) for n, o in optimal.items() if len(o) < 4
        },
    }


def _met(value: float | None, limit: float, above: bool = False) -> bool:
    """Return whether ``value`` exists and is under (or, with ``above``, at least) ``limit``."""
    if value is None:
        return False
    return value >= limit if above else value < limit


def targets(
    tasks: dict[str, dict[str, Any]],
    best: dict[str, Any],
    replan: dict[str, Any],
    bench: dict[str, Any],
) -> dict[str, Any]:
    """Judge the five targets and return each with its numbers."""
    a, b, c = {}, {}, {}
    for name, record in tasks.items():
        pyper = record["pyperplan_landmark"]
        ours = record["toolsmith"]["lmcount"]
        count = median(ours["expansions_pyperplan_count"])
        a[name] = {
            "toolsmith": count,
            "pyperplan_median": pyper["median_expansions"],
            "pyperplan_min": min(e or 0 for e in pyper["expansions"]),
            "met": count <= pyper["median_expansions"],
            "met_vs_min": count <= min(e or 0 for e in pyper["expansions"]),
        }
        ratio = pyper["median_seconds"] / ours["median_seconds"]
        b[name] = {"ratio": round(ratio, 2), "met": ratio >= TARGET_SPEEDUP}
        if best["overall"] is not None:
            ours_s = record["toolsmith"][best["overall"]]["median_seconds"]
            fd_s = record["fast_downward"]["median_seconds"]
            c[name] = {
                "seconds": ours_s,
                "fast_downward_seconds": fd_s,
                "ratio_to_fast_downward": round(ours_s / fd_s, 2),
                "met": ours_s < TARGET_OPTIMAL_S,
            }
    return {
        "a_expansions_le_pyperplan": {"met": all(v["met"] for v in a.values()), "tasks": a},
        "b_speedup_vs_pyperplan_ge_5": {"met": all(v["met"] for v in b.values()), "tasks": b},
        "c_fastest_optimal_under_0_4_s": {
            "config": best["overall"],
            "met": bool(c) and all(v["met"] for v in c.values()),
            "tasks": c,
        },
        "d_later_attempts_under_0_1_s": {
            "mean_later_attempt_s": replan["mean_later_attempt_s"],
            "met": _met(replan["mean_later_attempt_s"], TARGET_LATER_ATTEMPT_S),
        },
        "e_bench_real_under_120_s": {
            "seconds": bench.get("seconds"),
            "timed": bench.get("timed"),
            "met": _met(bench.get("seconds"), TARGET_BENCH_S),
        },
    }


def _cell(run: dict[str, Any]) -> str:
    """Return ``seconds (plan length)`` of a summarized configuration, or its failure."""
    if run["status"] != ["solved"]:
        return "/".join(run["status"])
    return f"{run['median_seconds']:.3f} ({run['plan_length']})"


def _lmcut_cell(run: dict[str, Any] | None) -> str:
    """Return pyperplan LM-cut's time, ``timeout`` or ``skipped``."""
    if run is None:
        return "skipped"
    if run["timed_out"]:
        return f"timeout ({run['limit_s']:g} s)"
    return f"{run['seconds']:.2f}"


def _versus_pyperplan_table(tasks: dict[str, dict[str, Any]], lmcut: dict[str, Any]) -> list[str]:
    """Return Markdown lines of toolsmith A* + lmcount against pyperplan A* + landmark."""
    lines = [
        "| task | pyperplan A*+landmark s | toolsmith A*+lmcount s (search only) | speedup | "
        "pyperplan expansions (median, min-max) | toolsmith expanded | toolsmith expansions "
        "(pyperplan's count) | plan length (pyperplan / toolsmith) | pyperplan A*+LM-cut s |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, record in tasks.items():
        pyper, ours = record["pyperplan_landmark"], record["toolsmith"]["lmcount"]
        counts = [e or 0 for e in pyper["expansions"]]
        lines.append(
            f"| {name} | {pyper['median_seconds']:.3f} | {ours['median_seconds']:.3f} "
            f"({ours.get('median_search_seconds', float('nan')):.3f}) | "
            f"{round(pyper['median_seconds'] / ours['median_seconds'], 2):.1f}x | "
            f"{median(counts):g} ({min(counts)}-{max(counts)}) | {median(ours['expanded']):g} | "
            f"{median(ours['expansions_pyperplan_count']):g} | "
            f"{pyper['plan_length']} / {ours['plan_length']} | {_lmcut_cell(lmcut.get(name))} |"
        )
    return lines


def _optimal_table(tasks: dict[str, dict[str, Any]]) -> list[str]:
    """Return Markdown lines of every admissible toolsmith configuration against Fast Downward."""
    lines = [
        "| task | Fast Downward A*+LM-cut s (length) | "
        + " | ".join(f"toolsmith A*+{h} s (length)" for h in ADMISSIBLE)
        + " | fastest optimal | its time / Fast Downward |",
        "|---|---:|" + "---:|" * len(ADMISSIBLE) + "---|---:|",
    ]
    for name, record in tasks.items():
        fd = record["fast_downward"]
        best = record["fastest_optimal"]
        ratio = (
            f"{record['toolsmith'][best]['median_seconds'] / fd['median_seconds']:.2f}"
            if best
            else "-"
        )
        cells = " | ".join(_cell(record["toolsmith"][h]) for h in ADMISSIBLE)
        lines.append(
            f"| {name} | {fd['median_seconds']:.3f} ({fd['plan_length']}) | {cells} | "
            f"{best or 'none'} | {ratio} |"
        )
    return lines


def _target_lines(result: dict[str, Any]) -> list[str]:
    """Return Markdown bullet lines of the targets, met or missed, with their numbers."""
    t = result["targets"]
    mark = {True: "met", False: "**missed**"}
    a = ", ".join(
        f"{n} {v['toolsmith']:g} vs {v['pyperplan_median']:g}"
        for n, v in t["a_expansions_le_pyperplan"]["tasks"].items()
    )
    b = ", ".join(
        f"{n} {v['ratio']:.1f}x" for n, v in t["b_speedup_vs_pyperplan_ge_5"]["tasks"].items()
    )
    c_t = t["c_fastest_optimal_under_0_4_s"]
    c = ", ".join(
        f"{n} {v['seconds']:.3f} s ({v['ratio_to_fast_downward']:.2f}x FD)"
        for n, v in c_t["tasks"].items()
    )
    d, e = t["d_later_attempts_under_0_1_s"], t["e_bench_real_under_120_s"]
    return [
        f"- (a) A*+lmcount expansions (pyperplan's count) <= pyperplan's on every task: "
        f"{mark[t['a_expansions_le_pyperplan']['met']]} ({a})",
        f"- (b) pyperplan time / toolsmith time >= 5 on every task: "
        f"{mark[t['b_speedup_vs_pyperplan_ge_5']['met']]} ({b})",
        f"- (c) fastest optimal configuration (A*+{c_t['config']}) under 0.4 s on every task: "
        f"{mark[c_t['met']]} ({c})",
        f"- (d) later attempts under 0.1 s on average: {mark[d['met']]} "
        f"({d['mean_later_attempt_s']:.4f} s)",
        f"- (e) bench real fs+h, 60 sets, --jobs 2, under 120 s: {mark[e['met']]} "
        f"({e['seconds']} s; {e['timed']})",
    ]


def _replanning_lines(replan: dict[str, Any], bench: dict[str, Any]) -> list[str]:
    """Return Markdown lines of the replanning cost and the whole benchmark run."""
    lines = [
        "| tool | mean first attempt s | mean later attempt s | later attempts | "
        "mean failed attempts |",
        "|---|---:|---:|---:|---:|",
    ]
    for tool, row in replan["per_tool"].items():
        later = row["mean_later_attempt_s"]
        lines.append(
            f"| {tool} | {row['mean_first_attempt_s']:.4f} | "
            f"{'-' if later is None else f'{later:.4f}'} | {row['later_attempts']} | "
            f"{row['mean_failed_attempts']:.1f} |"
        )
    lines.append(
        f"| all {replan['cases']} sets | {replan['mean_first_attempt_s']:.4f} | "
        f"{replan['mean_later_attempt_s']:.4f} | {replan['later_attempts']} | "
        f"{replan['mean_failed_attempts']:.1f} |"
    )
    lines += [
        "",
        f"Successes: {replan['success']}/{replan['cases']}. Attempt seconds are search time "
        f"only; the {replan['cases']} cases took {replan['total_case_wall_s']:.1f} s in-process "
        f"in all, of which {replan['total_search_s']:.1f} s searching (the rest is set-up "
        "outside the searches: a heuristic per set of excluded constructions, scoring).",
        f"Whole benchmark (fs+h, {replan['cases']} sets, {bench.get('jobs')} jobs): "
        f"{bench.get('seconds')} s, {bench.get('success')} successes ({bench.get('timed')}).",
    ]
    return lines


def _intro(result: dict[str, Any]) -> str:
    """Return the paragraph that says where, when and how the numbers were taken."""
    machine, repeats = result["machine"], result["repeats"]
    lmcut = (
        f"one call, {repeats['pyperplan_lmcut_limit_s']:g} s limit"
        if repeats["pyperplan_lmcut"]
        else "skipped (--quick)"
    )
    return (
        f"{result['date']}, {machine['nproc']} CPUs ({machine['cpu']}), Python "
        f"{machine['python']}, {machine['platform']}. Whole-process wall times in seconds, "
        f"median of {repeats['toolsmith_and_fast_downward']} calls (pyperplan A*+landmark: "
        f"{repeats['pyperplan_landmark']}; pyperplan A*+LM-cut: {lmcut}). Toolsmith counts as "
        "expanded only nodes whose successors it generated, so not the goal; pyperplan also "
        "counts the goal's pop, so toolsmith's expanded + 1 is the comparable count. "
        "Pyperplan's counts vary from run to run: its tie-breaking depends on Python's "
        "randomised string hashing."
        + _background_note(result["background_cores"], machine["nproc"])
    )


def _background_note(background: dict[str, float], nproc: int) -> str:
    """Return a sentence on how busy other processes kept the machine during the run."""
    whole = background["whole run"]
    busiest = max((k for k in background if k != "whole run"), key=lambda k: background[k])
    note = (
        f" Other processes kept {whole:.2f} of the {nproc} cores busy on average during the "
        f"run (most during {busiest}: {background[busiest]:.2f})"
    )
    if whole > BUSY_CORES:
        return note + "; absolute times are inflated by that load, ratios less so."
    return note + "."


def markdown(result: dict[str, Any]) -> str:
    """Return the Markdown summary of a benchmark result."""
    lines = [
        "## Planner benchmark",
        "",
        _intro(result),
        "",
        "### Toolsmith A* + landmark count (no feature score) against pyperplan 2.1",
        "",
        *_versus_pyperplan_table(result["tasks"], result["pyperplan_lmcut"]),
        "",
        "### Admissible configurations against Fast Downward (translate + search, end to end)",
        "",
        *_optimal_table(result["tasks"]),
        "",
        f"Fastest configuration optimal on every task: A*+{result['fastest_optimal']['overall']} "
        f"(worst task {result['fastest_optimal']['overall_max_seconds']:.3f} s). Process start "
        f"alone costs {result['startup']['python_s']:.3f} s for the interpreter and "
        f"{result['startup']['toolsmith_help_s']:.3f} s for `toolsmith --help` (with bytecode "
        f"cached, as in every timing here; "
        f"{result['startup']['toolsmith_help_nowrite_s']:.3f} s with PYTHONDONTWRITEBYTECODE=1 "
        "and no `__pycache__` in the project, when it compiles its sources on every call).",
        "",
        "### Replanning cost (fs+h, 60 generated scene sets, in-process)",
        "",
        *_replanning_lines(result["replanning"], result["bench_real"]),
        "",
        "### Targets",
        "",
        *_target_lines(result),
    ]
    return "\n".join(lines) + "\n"
