"""``toolsmith bench real``, ``sets`` and ``sim``: the benchmarks, their tables and exit codes.

``real`` runs the recorded scene sets through the planner (:mod:`executive.lab.real_bench`),
``sets`` draws scene-set manifests from a score table, and ``sim`` runs a scenario suite with the
executive (:mod:`executive.lab.sim_sweep`: a local spawn process pool or Ray tasks, saved after
every case and resumable).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from toolsmith.executive.cli.options import (
    CONFIG_NAMES,
    Subcommands,
    add_command,
    budget_option,
    config_names,
    jobs_option,
    models_option,
    out_option,
    robustness_options,
    seed_option,
)

if TYPE_CHECKING:
    from rich.console import Console

    from toolsmith.executive.cli.tables import TableData
    from toolsmith.executive.lab.sim_sweep import SimSweep
    from toolsmith.planner.benchmark import BenchmarkSummary
    from toolsmith.planner.case_record import CaseRecord

CONFIG_HELP = "comma-separated configs (" + ", ".join(CONFIG_NAMES) + ")"

RESTART_HELP = (
    "start a fresh results file instead of resuming --out (the old file is replaced at the "
    "first save); without it a file of another run is refused"
)

BACKENDS = ("local", "ray")
"""Accepted ``--backend`` values: ``local`` (a process pool, the default) or ``ray`` (Ray tasks)."""

RAY_MISSING = (
    "--backend ray needs ray, an optional extra: pip install 'toolsmith[ray]' "
    "(or use --backend local)"
)
"""The one line for ``--backend ray`` without ray installed."""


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
    real.add_argument("--config", default="fs+h", metavar="CONFIGS",
                      help=CONFIG_HELP[:-1] + "; baselines with FS+H's search: random, shape, "
                      "material, oracle)")  # fmt: skip
    real.add_argument(
        "--no-escalate", action="store_true", help="keep trust (the paper's trust columns)"
    )
    real.add_argument(
        "--time-limit",
        type=float,
        default=120.0,
        metavar="S",
        help="wall-clock limit in seconds of each task's parsing and grounding (done once, "
        "before the first case) and of each planning call (its searches, the escalated one "
        "included)",
    )
    real.add_argument("--restart", action="store_true", help=RESTART_HELP)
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
        epilog="example: toolsmith bench sim --suite worlds/data/suites/paper-sim "
        "--config fs+h,ucs --jobs 2 --out results/sim.json",
        parents=[
            jobs_option(),
            budget_option(),
            models_option(),
            robustness_options(),
            out_option("FILE.json", "results file (resumed)"),
        ],
    )
    sim.add_argument("--suite", required=True, metavar="DIR", help="suite folder (manifest.json)")
    sim.add_argument("--config", default="fs+h", metavar="CONFIGS",
                     help=CONFIG_HELP[:-1] + "; baselines with FS+H's search: random, shape, "
                     "material, memo (needs --memo-from), oracle)")  # fmt: skip
    sim.add_argument("--seeds", type=int, default=3, metavar="N",
                     help="run every scene as its first N perturbed copies, the copies its "
                     "truth was decided over (scenes of a hand-written manifest without copies "
                     "run once)")  # fmt: skip
    sim.add_argument("--memo-from", default=None, metavar="DIR",
                     help="the memo baseline's other suite: constructions ranked by how often "
                     "they worked there (default: none; --config memo needs it)")  # fmt: skip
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
        choices=BACKENDS,
        help="local: a process pool; ray: Ray tasks on the cluster at RAY_ADDRESS, else on a "
        "local Ray with --jobs CPUs (needs the extra: pip install 'toolsmith[ray]')",
    )
    sim.add_argument("--restart", action="store_true", help=RESTART_HELP)
    sim.set_defaults(handler=bench_sim_command)


def bench_real_command(args: argparse.Namespace) -> int:
    """Run the real benchmark, print the paper's tables and write the results JSON.

    Returns:
        0 when every case ran (whatever its outcome).

    Raises:
        PlannerError: Bad options or inputs (the CLI exits 2).
        FileAccessError: ``--out`` cannot be written (checked before any case runs).
    """
    from rich.console import Console

    from toolsmith.executive.cli.tables import stdout_console
    from toolsmith.executive.lab.real_bench import (
        real_header,
        real_identity,
        real_resumed,
        run_real_benchmark,
    )
    from toolsmith.planner.benchmark import BenchmarkOptions
    from toolsmith.planner.rankings import REAL_RANKINGS
    from toolsmith.planner.scene_sets import find_scene_sets
    from toolsmith.worlds.files import check_output_file

    check_output_file(Path(args.out), "--out")
    options = BenchmarkOptions(
        pddl_root=Path(args.pddl),
        scores=Path(args.scores),
        configs=config_names(args.config, REAL_RANKINGS),
        budget=args.budget,
        escalate=not args.no_escalate,
        time_limit_s=args.time_limit,
    )
    scenes = find_scene_sets(args.sets)
    identity = real_identity(scenes, options, Path(args.sets))
    folders = (args.sets, args.pddl, args.scores)
    header = real_header(options, folders, args.budget, args.jobs, identity)
    out = Path(args.out)
    done = () if args.restart else real_resumed(out, identity, scenes, options.configs)
    err = Console(stderr=True)
    if done:
        left = len(scenes) * len(options.configs) - len(done)
        err.print(f"resuming {out}: {len(done)} cases done, {left} to run")
    records, summary = run_real_benchmark(scenes, options, args.jobs, out, header, err, done)
    _print_tables(summary, records, options.configs, stdout_console())
    err.print(f"wrote {args.out} ({len(records)} cases, {summary['wall_seconds']:.1f} s)")
    return 0


def bench_sim_command(args: argparse.Namespace) -> int:
    """Run the simulated benchmark, write the results JSON and print the summary table.

    Returns:
        0 when every case ran (whatever its outcome).

    Raises:
        ExecutiveError, PlannerError, PerceptionError: Bad input (the CLI exits 2).
        FileAccessError: ``--out`` cannot be written (checked before any case runs).
    """
    import time

    from rich.console import Console

    from toolsmith.executive.lab.sim_sweep import run_sweep, start_sweep
    from toolsmith.worlds.files import check_output_file

    check_output_file(Path(args.out), "--out")
    sweep = _sweep(args)
    start = start_sweep(sweep)
    err = Console(stderr=True)
    warn_parameters(sweep, err)
    if start.done:
        err.print(f"resuming {sweep.out}: {len(start.done)} cases done, {len(start.todo)} to run")
    started = time.perf_counter()
    records = run_sweep(sweep, start, err)
    _print_summary(records, sweep.configs)
    err.print(f"wrote {sweep.out} ({len(records)} cases, {time.perf_counter() - started:.1f} s)")
    return 0


def _sweep(args: argparse.Namespace) -> SimSweep:
    """Check ``bench sim``'s arguments and return what it runs.

    Raises:
        ExecutiveError: A bad ``--backend`` or ``--per-tool``.
        PerceptionError: The models are missing (checked before any worker starts).
    """
    from toolsmith.executive.behaviours.base import Robustness
    from toolsmith.executive.errors import ExecutiveError
    from toolsmith.executive.lab.bench_sim import first_per_tool, list_scenes, memo_table, with_memo
    from toolsmith.executive.lab.frozen_parameters import frozen_parameters, parameter_differences
    from toolsmith.executive.lab.sim_sweep import SimSweep
    from toolsmith.executive.live_scores import load_components
    from toolsmith.perception.model_folder import DEFAULT_MODELS_DIR
    from toolsmith.planner.rankings import RANKINGS

    check_backend(args.backend)
    configs = config_names(args.config, RANKINGS)
    listing = list_scenes(Path(args.suite), args.seeds)
    if "memo" in configs:
        if args.memo_from is None:
            raise ExecutiveError("--config memo needs --memo-from DIR (another suite's folder)")
        listing = with_memo(listing, memo_table(Path(args.memo_from), Path(args.suite)))
    if args.per_tool is not None:
        if args.per_tool < 1:
            raise ExecutiveError(f"--per-tool must be >= 1, got {args.per_tool}")
        listing = first_per_tool(listing, args.per_tool)
    models = Path(args.models) if args.models else DEFAULT_MODELS_DIR
    load_components(models)  # fail on missing models before any worker starts
    differences = parameter_differences(Path(args.suite), frozen_parameters())
    return SimSweep(listing, configs, models, Path(args.out), args.budget,
                    not args.no_escalate, args.backend, args.jobs, args.per_tool,
                    args.restart, args.seeds, args.memo_from,
                    Robustness(args.recoveries, args.prior_jitter,
                               not args.no_recovery_moves),
                    None if differences is None else tuple(differences))  # fmt: skip


def warn_parameters(sweep: SimSweep, err: Console) -> None:
    """Say when the suite's truth was verified under parameters other than this code's."""
    where = sweep.listing.folder
    if sweep.suite_parameters is None:
        err.print(f"note: {where} records no parameters.json: under which code and meshes its "
                  "truth was verified is not known", highlight=False)  # fmt: skip
    elif sweep.suite_parameters:
        err.print(f"note: {where}'s truth was verified under other parameters than this code's "
                  f"({'; '.join(sweep.suite_parameters)}): its working pairs are that code's "
                  "physics (recorded in the results' options)", highlight=False)  # fmt: skip


def check_backend(backend: str) -> None:
    """Fail early on an unknown backend, or on ``ray`` when ray is not installed.

    Raises:
        ExecutiveError: The backend is unknown, or ray cannot be imported (how to install it said).
    """
    from toolsmith.executive.errors import ExecutiveError

    if backend not in BACKENDS:
        raise ExecutiveError(f"unknown --backend {backend!r} (known: {', '.join(BACKENDS)})")
    if backend == "ray":
        try:
            import ray  # noqa: F401  (only whether it imports)
        except ImportError:
            raise ExecutiveError(RAY_MISSING) from None


def summary_rows(records: list[CaseRecord], configs: tuple[str, ...]) -> list[list[str]]:
    """Return per config: name, successes/cases, mean failed attempts, mean nodes, mean sim s."""
    rows = []
    for name in configs:
        group = [r for r in records if r.config == name]
        if not group:
            continue
        n = len(group)
        rows.append(
            [
                name,
                f"{sum(r.success for r in group)}/{n}",
                f"{sum(r.failed_attempts for r in group) / n:.2f}",
                f"{sum(r.nodes_expanded for r in group) / n:.0f}",
                f"{sum(r.wall_s or 0.0 for r in group) / n:.1f}",
                f"{sum(r.sim_s or 0.0 for r in group) / n:.1f}",
            ]
        )
    return rows


def _print_summary(records: list[CaseRecord], configs: tuple[str, ...]) -> None:
    """Print ``bench sim``'s summary table to stdout, within the terminal's width."""
    from toolsmith.executive.cli.tables import TableData, print_table, stdout_console

    table = TableData(
        "bench sim: per config (means per case)",
        ("config", "success", "failed attempts", "nodes", "wall s", "sim s"),
    )
    for row in summary_rows(records, configs):
        table.add_row(*row)
    print_table(stdout_console(), table)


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
        FileAccessError: ``--out`` cannot be written (checked before anything is drawn).
    """
    from toolsmith.planner.errors import PlannerError
    from toolsmith.planner.scene_sets import generate_scene_sets, write_scene_set
    from toolsmith.planner.score_table import TableScoreSource
    from toolsmith.worlds.files import check_output_folder, write_atomic

    out = Path(args.out)
    check_output_folder(out, "--out")
    if args.per_tool < 1:
        raise PlannerError(f"--per-tool must be >= 1, got {args.per_tool}")
    scores = TableScoreSource(args.scores)
    sets = generate_scene_sets(scores, args.per_tool, args.seed)
    for scene in sets:
        write_scene_set(scene, out, write_atomic)
    print(f"wrote {len(sets)} scene sets under {out} (seed {args.seed})")
    return 0
