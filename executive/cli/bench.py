"""``toolsmith bench real`` and ``bench sets``: run the real-data benchmark, print tables."""

from __future__ import annotations

import argparse
import platform
import sys
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from toolsmith.executive.cli.options import (
    CONFIG_NAMES,
    Subcommands,
    add_command,
    budget_option,
    config_names,
    jobs_option,
    models_option,
    out_option,
    seed_option,
)

if TYPE_CHECKING:
    from rich.console import Console

    from toolsmith.executive.cli.tables import TableData
    from toolsmith.planner.benchmark import BenchmarkOptions, BenchmarkSummary
    from toolsmith.planner.case_record import CaseRecord

CONFIG_HELP = "comma-separated configs (" + ", ".join(CONFIG_NAMES) + ")"


def register(commands: Subcommands) -> None:
    """Add ``toolsmith bench`` with ``real``, ``sets`` and ``sim``.

    Args:
        commands: The top-level subparsers.
    """
    bench = add_command(
        commands,
        "bench",
        help="benchmarks on recorded data",
        description="Benchmarks that reproduce the paper's tables.",
    )
    sub = bench.add_subparsers(dest="bench_command", metavar="{real,sets,sim}", required=True)
    _sim_parser(sub)
    _real_parser(sub)
    sets = add_command(
        sub,
        "sets",
        help="generate scene-set manifests from a score table",
        description="Draw cases from the objects of a score table: per tool, a working "
        "construction among the attachable pairs plus distractors, shuffled (seeded).",
        epilog="example: toolsmith bench sets --scores ../shared/data/robogyver/scores "
        "--out sets/ --per-tool 10 --seed 0",
        parents=[
            out_option("DIR", "folder to write into"),
            seed_option(0, "random seed", metavar="SEED"),
        ],
    )
    sets.add_argument("--scores", required=True, metavar="DIR", help="score-table folder")
    sets.add_argument("--per-tool", type=int, default=10, metavar="N", help="cases per tool")
    sets.set_defaults(handler=bench_sets_command)


def _real_parser(sub: Subcommands) -> None:
    """Add ``toolsmith bench real``."""
    real = add_command(
        sub,
        "real",
        help="run scene sets with an oracle, replanning after each failed construction",
        description="Run every scene-set manifest under --sets (recursively) for every config; "
        "an oracle accepts only the manifest's truth, and the planner replans until success, "
        "exhaustion or the budget. Prints the paper's Table 1 (per domain) and Table 3 (per "
        "tool, trusted vs escalated) and writes every case to --out.",
        epilog="example: toolsmith bench real --sets sets/ --pddl ../shared/data/robogyver/pddl "
        "--scores ../shared/data/robogyver/scores --config fs+h,h --jobs 2 --out results.json",
        parents=[budget_option(), jobs_option(), out_option("FILE.json", "results file")],
    )
    real.add_argument("--sets", required=True, metavar="DIR", help="folder of *.json manifests")
    real.add_argument(
        "--pddl",
        required=True,
        metavar="DIR",
        help="folder with <domain>/domain.pddl and <domain>/<tool>/task01.pddl",
    )
    real.add_argument("--scores", required=True, metavar="DIR", help="score-table folder")
    real.add_argument("--config", default="fs+h", metavar="CONFIGS", help=CONFIG_HELP)
    real.add_argument(
        "--no-escalate", action="store_true", help="keep trust (the paper's trust columns)"
    )
    real.add_argument(
        "--time-limit",
        type=float,
        default=120.0,
        metavar="S",
        help="per-search wall-clock limit in seconds",
    )
    real.set_defaults(handler=bench_real_command)


def _sim_parser(sub: Subcommands) -> None:
    """Add ``toolsmith bench sim``."""
    sim = add_command(
        sub,
        "sim",
        help="run a scenario suite end to end with the executive, every scene x config",
        description="Run every accepted scene of a `toolsmith suite build` folder under every "
        "config with the executive (physics decides each attempt); the results file is saved "
        "after every case and an interrupted run resumes from it.",
        epilog="example: toolsmith bench sim --suite suites/paper-sim --config fs+h,ucs "
        "--jobs 2 --out results/sim.json",
        parents=[
            jobs_option(),
            budget_option(),
            models_option(),
            out_option("FILE.json", "results file (resumed)"),
        ],
    )
    sim.add_argument("--suite", required=True, metavar="DIR", help="suite folder (manifest.json)")
    sim.add_argument("--config", default="fs+h", metavar="CONFIGS", help=CONFIG_HELP)
    sim.add_argument(
        "--per-tool",
        type=int,
        default=None,
        metavar="N",
        help="only the first N accepted scenes of each tool (default: all)",
    )
    sim.add_argument(
        "--no-escalate",
        action="store_true",
        help="keep trusting the sensors (the paper's trusted columns, Table 3)",
    )
    sim.add_argument(
        "--backend",
        default="local",
        choices=("local", "ray"),
        help="local: a process pool; ray: Ray tasks on the cluster at RAY_ADDRESS, else on a "
        "local Ray with --jobs CPUs (needs the extra: pip install 'toolsmith[ray]')",
    )
    sim.set_defaults(handler=bench_sim_command)


def bench_sim_command(args: argparse.Namespace) -> int:
    """Run ``toolsmith bench sim`` (:mod:`executive.cli.bench_sim`, imported only now).

    Returns:
        0 when every case ran.
    """
    from toolsmith.executive.cli.bench_sim import run_bench_sim

    return run_bench_sim(args)


def bench_real_command(args: argparse.Namespace) -> int:
    """Run the real benchmark, print the paper's tables and write the results JSON.

    Raises:
        PlannerError: Bad options or inputs (the CLI exits 2).
    """
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    from toolsmith.executive.cli.tables import stdout_console
    from toolsmith.executive.lab.json_files import write_json_atomic
    from toolsmith.planner.benchmark import BenchmarkOptions, run_benchmark, summarize
    from toolsmith.planner.errors import PlannerError
    from toolsmith.planner.scene_sets import find_scene_sets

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
    _print_tables(summary, records, options.configs, stdout_console())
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
    summary: BenchmarkSummary,
    records: list[CaseRecord],
    configs: tuple[str, ...],
    console: Console,
) -> None:
    """Print Table 1 (per domain: nodes and failed attempts) and Table 3 (per tool: trust)."""
    from toolsmith.executive.cli.tables import print_table

    print_table(console, _table1(summary, configs))
    print_table(console, _table3(records, configs))
    print_table(console, _overall(summary))


def _table1(summary: BenchmarkSummary, configs: tuple[str, ...]) -> TableData:
    """Return Table 1: per domain and config, mean nodes expanded and failed attempts."""
    from toolsmith.executive.cli.tables import TableData

    headers = [f"{name} {what}" for name in configs for what in ("nodes", "failed")]
    table = TableData(
        "Table 1: nodes expanded and failed attempts per domain (means)", ("domain", *headers)
    )
    for domain, per_config in summary["domains"].items():
        cells: list[str] = []
        for name in configs:
            stats = per_config.get(name)
            cells += (
                [f"{stats['mean_nodes_expanded']:.0f}", f"{stats['mean_failed_attempts']:.2f}"]
                if stats
                else ["-", "-"]
            )
        table.add_row(domain, *cells)
    return table


def _table3(records: list[CaseRecord], configs: tuple[str, ...]) -> TableData:
    """Return Table 3 (the planner's one builder): per tool, trusted sensors and escalated."""
    from toolsmith.executive.cli.tables import TableData
    from toolsmith.planner.benchmark import uses_trust
    from toolsmith.planner.case_record import TABLE3_TITLE, table3

    head, rows = table3(records, configs, uses_trust)
    table = TableData(TABLE3_TITLE, tuple(head))
    for row in rows:
        table.add_row(*row)
    return table


def _overall(summary: BenchmarkSummary) -> TableData:
    """Return the overall table: per config, successes and means."""
    from toolsmith.executive.cli.tables import TableData

    table = TableData(
        "Overall", ("config", "success", "failed attempts", "nodes", "search s"), keys=1
    )
    for name, stats in summary["configs"].items():
        table.add_row(
            name,
            f"{stats['success']}/{stats['cases']}",
            f"{stats['mean_failed_attempts']:.2f}",
            f"{stats['mean_nodes_expanded']:.0f}",
            f"{stats['mean_search_seconds']:.3f}",
        )
    return table


def bench_sets_command(args: argparse.Namespace) -> int:
    """Generate scene-set manifests from a score table.

    Raises:
        PlannerError: A bad ``--per-tool`` or score table (the CLI exits 2).
    """
    from toolsmith.planner.errors import PlannerError
    from toolsmith.planner.scene_sets import generate_scene_sets, write_scene_set
    from toolsmith.planner.score_table import TableScoreSource

    if args.per_tool < 1:
        raise PlannerError(f"--per-tool must be >= 1, got {args.per_tool}")
    scores = TableScoreSource(args.scores)
    sets = generate_scene_sets(scores, args.per_tool, args.seed)
    out = Path(args.out)
    for scene in sets:
        write_scene_set(scene, out)
    print(f"wrote {len(sets)} scene sets under {out} (seed {args.seed})")
    return 0
