"""``toolsmith bench real`` and ``bench sets``: run the real-data benchmark, print tables."""

from __future__ import annotations

import argparse
import platform
import sys
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from toolsmith.executive.lab.json_files import write_json_atomic
from toolsmith.planner.benchmark import (
    BenchmarkOptions,
    BenchmarkSummary,
    config_named,
    run_benchmark,
    summarize,
    uses_trust,
)
from toolsmith.planner.case_record import TABLE3_TITLE, CaseRecord, table3
from toolsmith.planner.errors import PlannerError
from toolsmith.planner.scene_sets import find_scene_sets, generate_scene_sets, write_scene_set
from toolsmith.planner.score_table import TableScoreSource


def config_names(text: str) -> tuple[str, ...]:
    """Split and check a comma-separated list of configuration names."""
    names = tuple(dict.fromkeys(part.strip() for part in text.split(",") if part.strip()))
    if not names:
        raise PlannerError("--config: give at least one configuration")
    for name in names:
        config_named(name)
    return names


def bench_real_command(args: argparse.Namespace) -> int:
    """Run the real benchmark, print the paper's tables and write the results JSON."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    if args.jobs < 1:
        raise PlannerError(f"--jobs must be >= 1, got {args.jobs}")
    if args.budget is not None and args.budget < 0:
        raise PlannerError(f"--budget must be >= 0, got {args.budget}")
    options = BenchmarkOptions(
        pddl_root=Path(args.pddl),
        scores=Path(args.scores),
        configs=config_names(args.config),
        budget=args.budget,
        escalate=not args.no_escalate,
        time_limit_s=args.time_limit,
    )
    scenes = find_scene_sets(args.sets)
    err = Console(stderr=True)
    started = time.perf_counter()
    columns = (
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
    )
    header = _header(args, options)
    partial: list[CaseRecord] = []
    saved = [time.perf_counter()]

    def finished(done: int, total: int, records: list[CaseRecord]) -> None:
        progress.update(bar, completed=done)
        partial.extend(records)
        # Save what is done every few seconds: an interrupted run keeps its finished cases.
        if time.perf_counter() - saved[0] > 5.0 and done < total:
            cases = [r.to_json() for r in partial]
            write_json_atomic(Path(args.out), {**header, "complete": False, "cases": cases})
            saved[0] = time.perf_counter()

    with Progress(*columns, console=err, transient=False) as progress:
        bar = progress.add_task("cases", total=len(scenes) * len(options.configs))
        records = run_benchmark(scenes, options, jobs=args.jobs, progress=finished)
    summary = summarize(records)
    summary["wall_seconds"] = round(time.perf_counter() - started, 3)
    cases = [r.to_json() for r in records]
    results = {**header, "complete": True, "cases": cases, "summary": summary}
    write_json_atomic(Path(args.out), results)
    # Off a terminal rich assumes 80 columns, which truncates the tables' cells.
    console = Console(width=None if sys.stdout.isatty() else 160)
    _print_tables(summary, records, options.configs, console)
    err.print(f"wrote {args.out} ({len(records)} cases, {summary['wall_seconds']:.1f} s)")
    return 0


def _header(args: argparse.Namespace, options: BenchmarkOptions) -> dict[str, Any]:
    """Return the results file's description of the run."""
    return {
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "command": "toolsmith " + " ".join(sys.argv[1:]),
        "machine": {"python": platform.python_version(), "platform": platform.platform()},
        "options": {
            "sets": str(args.sets),
            "pddl": str(args.pddl),
            "scores": str(args.scores),
            "configs": list(options.configs),
            "budget": args.budget,
            "escalate": options.escalate,
            "jobs": args.jobs,
        },
    }


def _print_tables(
    summary: BenchmarkSummary, records: list[CaseRecord], configs: tuple[str, ...], console: Any
) -> None:
    """Print Table 1 (per domain: nodes and failed attempts) and Table 3 (per tool: trust)."""
    from rich.table import Table

    table1 = Table(title="Table 1: nodes expanded and failed attempts per domain (means)")
    table1.add_column("domain")
    for name in configs:
        table1.add_column(f"{name} nodes", justify="right")
        table1.add_column(f"{name} failed", justify="right")
    for domain, per_config in summary["domains"].items():
        cells = []
        for name in configs:
            stats = per_config.get(name)
            cells += (
                [f"{stats['mean_nodes_expanded']:.0f}", f"{stats['mean_failed_attempts']:.2f}"]
                if stats
                else ["-", "-"]
            )
        table1.add_row(domain, *cells)
    console.print(table1)
    head, rows = table3(records, configs, uses_trust)
    table3_view = Table(title=TABLE3_TITLE)
    table3_view.add_column(head[0])
    for column in head[1:]:
        table3_view.add_column(column, justify="right")
    for row in rows:
        table3_view.add_row(*row)
    console.print(table3_view)
    overall = Table(title="Overall")
    for column in ("config", "success", "failed attempts", "nodes", "search s"):
        overall.add_column(column, justify="right")
    for name, stats in summary["configs"].items():
        overall.add_row(
            name,
            f"{stats['success']}/{stats['cases']}",
            f"{stats['mean_failed_attempts']:.2f}",
            f"{stats['mean_nodes_expanded']:.0f}",
            f"{stats['mean_search_seconds']:.3f}",
        )
    console.print(overall)


def bench_sets_command(args: argparse.Namespace) -> int:
    """Generate scene-set manifests from a score table."""
    if args.per_tool < 1:
        raise PlannerError(f"--per-tool must be >= 1, got {args.per_tool}")
    scores = TableScoreSource(args.scores)
    sets = generate_scene_sets(scores, args.per_tool, args.seed)
    out = Path(args.out)
    for scene in sets:
        write_scene_set(scene, out)
    print(f"wrote {len(sets)} scene sets under {out} (seed {args.seed})")
    return 0
