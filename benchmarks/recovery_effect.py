"""What recovery from execution failures changes: two ``bench sim`` results, case by case.

Run from the repository root with the project's virtual environment::

    .venv/bin/python -m benchmarks.recovery_effect --before BEFORE.json --after AFTER.json
        [--config fs+h] [--within 39] [--out benchmarks/results/recovery_effect_<name>.json]

``--before`` is a sweep without issue 18's recoveries and estimates (main before it), ``--after``
the same suite, configs and copies with them; only the cases both ran are compared (the others
are listed as left out). For each file: cases solved, solved within
``--within`` failed attempts (the paper's 39 for faults-sim), mean failed attempts, physical and
execution failures a case (the arm's, after recoveries) with 95 % intervals resampling scenes,
recoveries, and the cases whose recorded truth pair the arm gave up on
(:func:`executive.lab.sim_metrics.truth_lost_to_execution`). Then after minus before, paired on
the same cases, the scenes gained and lost, and the wall time of the cases that needed exactly one
recovery (the issue's "a run with one recovery under 90 s"). Writes the comparison to ``--out``
and prints it as a table.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from benchmarks.outputs import check_out, write_json

ONE_RECOVERY_GOAL_S = 90.0
"""The issue's wall-time goal for a run with one recovery, s."""


def _label(cases: Sequence[Any], config: str, label: str) -> list[Any]:
    """The cases of ``config``, renamed to config ``label`` so both files pair by name."""
    return [dataclasses.replace(c, config=label) for c in cases if c.config == config]


def _truth_failed(cases: Sequence[Any]) -> dict[str, list[str]]:
    """Kind -> the cases whose recorded truth pair failed that way (a miss of the aim apart).

    ``aim_missed`` are the join's "the tip missed" and "the jaws missed": the executive counts
    them as construction failures, though they say the skill's aim (perception's estimate) was
    off, so they are listed on their own.
    """
    from toolsmith.executive.lab import sim_metrics as m

    out: dict[str, set[str]] = {}
    for case in cases:
        truth = case.sim.truth if case.sim is not None else None
        for attempt in m.failed_attempts(case):
            if truth is None or (attempt.action_part, attempt.handle) != truth:
                continue
            missed = attempt.sim is not None and " missed " in attempt.sim.reason
            out.setdefault("aim_missed" if missed else m.attempt_kind(attempt), set()).add(
                case.case
            )
    return {kind: sorted(names) for kind, names in sorted(out.items())}


def _summary(cases: Sequence[Any], within: int) -> dict[str, Any]:
    """One file's numbers."""
    from toolsmith.executive.lab import sim_metrics as m

    def interval(value: m.CaseValue) -> dict[str, Any]:
        return m.bootstrap_mean(m.by_scene(cases, value)).to_json()

    return {
        "cases": len(cases),
        "solved": sum(c.success for c in cases),
        f"solved_within_{within}": sum(c.success and c.failed_attempts <= within for c in cases),
        "failed_attempts": interval(lambda c: float(c.failed_attempts)),
        "physical_failures": interval(m.physical_failures),
        "execution_failures": interval(m.execution_failures),
        "recoveries": sum(m.recoveries(c) for c in cases),
        "truth_lost_to_execution": sorted(c.case for c in cases if m.truth_lost_to_execution(c)),
        "truth_failed": _truth_failed(cases),
        "wall_s_total": round(sum(c.sim.wall_s for c in cases if c.sim is not None), 1),
    }


def compare(before: Sequence[Any], after: Sequence[Any], within: int) -> dict[str, Any]:
    """Return the comparison of two sets of cases (configs labelled before and after)."""
    from toolsmith.executive.lab import sim_metrics as m

    cases = [*before, *after]
    solved = {
        name: {c.case for c in group if c.success and c.failed_attempts <= within}
        for name, group in (("before", before), ("after", after))
    }
    both = {c.case for c in before} & {c.case for c in after}

    def paired(value: m.CaseValue) -> dict[str, Any] | None:
        delta = m.paired_difference(cases, "after", "before", value)
        return None if delta is None else delta.to_json()

    one = [c for c in after if m.recoveries(c) == 1 and c.sim is not None]
    walls = sorted(c.sim.wall_s for c in one)
    return {
        "before": _summary(before, within),
        "after": _summary(after, within),
        "paired_after_minus_before": {
            "cases": len(both),
            "failed_attempts": paired(lambda c: float(c.failed_attempts)),
            f"solved_within_{within}": paired(
                lambda c: float(c.success and c.failed_attempts <= within)
            ),
            "physical_failures": paired(m.physical_failures),
            "execution_failures": paired(m.execution_failures),
        },
        "gained": sorted((solved["after"] - solved["before"]) & both),
        "lost": sorted((solved["before"] - solved["after"]) & both),
        "one_recovery": {
            "cases": len(one),
            "wall_s_median": statistics.median(walls) if walls else None,
            "wall_s_max": walls[-1] if walls else None,
            f"under_{ONE_RECOVERY_GOAL_S:g}_s": sum(w < ONE_RECOVERY_GOAL_S for w in walls),
        },
    }


def _table(result: dict[str, Any], within: int) -> str:
    """The comparison as a Markdown table."""

    def iv(x: dict[str, Any] | None) -> str:
        if x is None:
            return "-"
        low, high = x["ci95"]
        return f"{x['mean']:.2f} [{low:.2f}, {high:.2f}]"

    b, a, d = result["before"], result["after"], result["paired_after_minus_before"]
    key = f"solved_within_{within}"
    rows = [
        ("cases", b["cases"], a["cases"], d["cases"]),
        ("solved", b["solved"], a["solved"], ""),
        (f"solved within {within}", b[key], a[key], iv(d[key])),
        ("failed attempts a case", iv(b["failed_attempts"]), iv(a["failed_attempts"]),
         iv(d["failed_attempts"])),
        ("physical failures a case", iv(b["physical_failures"]), iv(a["physical_failures"]),
         iv(d["physical_failures"])),
        ("execution failures a case", iv(b["execution_failures"]), iv(a["execution_failures"]),
         iv(d["execution_failures"])),
        ("recoveries", b["recoveries"], a["recoveries"], ""),
        ("truth pair given up by the arm", len(b["truth_lost_to_execution"]),
         len(a["truth_lost_to_execution"]), ""),
        *((f"truth pair failed: {kind}", len(b["truth_failed"].get(kind, [])),
           len(a["truth_failed"].get(kind, [])), "")
          for kind in sorted(set(b["truth_failed"]) | set(a["truth_failed"]))),
        ("wall time of the cases, s", b["wall_s_total"], a["wall_s_total"], ""),
    ]  # fmt: skip
    lines = ["| | before | after | after - before, paired |", "|---|---:|---:|---:|"]
    lines += [f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} |" for r in rows]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Compare the two results files and write the comparison."""
    from toolsmith.executive.lab.report import ReportError, load_results

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--before", type=Path, required=True, help="results without recoveries")
    parser.add_argument("--after", type=Path, required=True, help="results with them")
    parser.add_argument("--config", default="fs+h", help="the config compared (default fs+h)")
    parser.add_argument("--within", type=int, default=39, help="failed attempts (default 39)")
    parser.add_argument("--out", type=Path, required=True, help="comparison JSON")
    args = parser.parse_args(argv)
    check_out(parser, args.out)
    try:
        before = _label(load_results(args.before).cases, args.config, "before")
        after = _label(load_results(args.after).cases, args.config, "after")
    except ReportError as exc:
        parser.error(str(exc))
    if not before or not after:
        parser.error(f"--config {args.config}: no cases in one of the files")
    common = {c.case for c in before} & {c.case for c in after}
    left_out = {"before": sorted({c.case for c in before} - common),
                "after": sorted({c.case for c in after} - common)}  # fmt: skip
    before = [c for c in before if c.case in common]
    after = [c for c in after if c.case in common]
    if not common:
        parser.error("the two files share no case")
    result = {**compare(before, after, args.within), "left_out": left_out}
    write_json(args.out, {"before_file": str(args.before), "after_file": str(args.after),
                          "config": args.config, "within": args.within, **result})  # fmt: skip
    print(_table(result, args.within))
    print(f"gained: {', '.join(result['gained']) or '-'}; lost: {', '.join(result['lost']) or '-'}")
    one = result["one_recovery"]
    print(f"cases with one recovery: {one['cases']}, wall median {one['wall_s_median']} s, "
          f"max {one['wall_s_max']} s")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
