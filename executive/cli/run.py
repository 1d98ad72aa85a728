"""``toolsmith run`` and ``toolsmith tree``: a scenario from the table to a finished task.

``run`` shows a live view (:mod:`executive.cli.run_view`) and ends with a summary. Exit code 0
when the task was done, 1 when it could not be, 2 on bad input. SIGTERM and SIGHUP stop a run
as Ctrl-C does (the motion braked, the trace and its summary written, the summary printed) with
``complete: false`` in the summary and exit code 128 + the signal (143 for SIGTERM).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

from toolsmith.executive.cli.options import (
    Subcommands,
    add_command,
    budget_option,
    count,
    models_option,
    out_option,
    robustness_options,
    seconds,
    seed_option,
)
from toolsmith.executive.cli.signals import StopSignals

if TYPE_CHECKING:
    from rich.console import Console

    from toolsmith.executive.behaviours.base import ExecutiveSettings
    from toolsmith.executive.live_scores import ScoringComponents
    from toolsmith.executive.operator import Operator
    from toolsmith.executive.runner import RunResult
    from toolsmith.worlds.scenario import Scenario

DEFAULT_TRACE_DIR = Path("traces")
"""Where a run's trace goes without ``--trace``: ``traces/<scenario>-<seed>.jsonl``."""


def register(commands: Subcommands) -> None:
    """Add ``toolsmith run`` and ``toolsmith tree``.

    Args:
        commands: The top-level subparsers.
    """
    _run_parser(commands)
    tree = add_command(
        commands,
        "tree",
        help="draw the executive's behaviour tree (no simulator)",
        description="Print the run tree as ASCII art (default) or Graphviz dot. With a "
        "scenario, the plan slot holds the plan that builds its intended construction.",
        epilog="example: toolsmith tree cooking-flip-eggs --dot | dot -Tpng -o tree.png",
        parents=[out_option("FILE", "write to FILE (default: standard output)", required=False)],
    )
    tree.add_argument(
        "scenario", nargs="?", metavar="SCENARIO", help="built-in name or file (default: none)"
    )
    style = tree.add_mutually_exclusive_group()
    style.add_argument("--dot", action="store_true", help="Graphviz dot text")
    style.add_argument("--ascii", action="store_true", help="ASCII art (the default)")
    tree.set_defaults(handler=_lazy_tree_command)


def _run_parser(commands: Subcommands) -> None:
    """Add ``toolsmith run``."""
    run = add_command(
        commands,
        "run",
        help="perceive, plan with FGS, build the tool, use it, repair the plan after failures",
        description="Run a simulated scenario from the table to a finished task: perceive the "
        "objects (camera, then a spectrometer scan of each), score them with the trained "
        "perception models, plan with Feature Guided Search, build the top construction with "
        "the arm, use it on the task and, after each failure, release the parts, go home and "
        "replan without the failed pair (escalating to shape scores alone when the trusted "
        "candidates run out). A live view shows the running behaviour, the plan and the "
        "attempts; a summary ends the run. Every run writes a JSONL trace (default "
        "traces/<scenario>-<seed>.jsonl) and a .summary.json beside it. SIGTERM and SIGHUP "
        "stop the run as Ctrl-C does. Exit code 0 when the task was done, 1 when it could not "
        "be (no candidate left, budget spent, aborted), 2 on bad input, 130 on a second "
        "Ctrl-C, 143 on SIGTERM, 129 on SIGHUP.",
        epilog="example: toolsmith run woodworking-hit-nail --budget 3 --trace hit.jsonl",
        parents=[
            seed_option(None, "world seed (default: the scenario's)"),
            budget_option(
                "stop after N failed attempts, vetoes included (default: no limit)", count
            ),
            models_option(),
            robustness_options(),
        ],
    )
    run.add_argument(
        "scenario",
        nargs="?",
        metavar="SCENARIO",
        help="built-in name or scenario file (default: cooking-flip-eggs)",
    )
    run.add_argument("--gui", action="store_true", help="watch in PyBullet's GUI (real time)")
    _run_options(run)
    run.set_defaults(handler=run_command)


def _run_options(run: argparse.ArgumentParser) -> None:
    """Add the run's time limits, its trace file and its operator."""
    run.add_argument(
        "--timeout",
        type=seconds,
        default=900.0,
        metavar="S",
        help="stop the run after S seconds of wall time, stopping motion smoothly",
    )
    run.add_argument(
        "--action-timeout",
        type=seconds,
        default=120.0,
        metavar="S",
        help="cancel a join or use after S simulated seconds",
    )
    run.add_argument(
        "--trace",
        default=None,
        metavar="FILE",
        help="trace file (default: traces/<scenario>-<seed>.jsonl)",
    )
    run.add_argument(
        "--operator",
        nargs="?",
        const="",
        default=None,
        metavar="FILE",
        help="review each construction: interactively, or from a decision script FILE "
        "(approve, veto, edit PART HANDLE, abort, abort-after N, otherwise ...; default: "
        "approve every construction)",
    )


def default_trace_path(scenario: str, seed: int) -> Path:
    """Return the default trace file of a run."""
    return DEFAULT_TRACE_DIR / f"{scenario}-{seed}.jsonl"


def _lazy_tree_command(args: argparse.Namespace) -> int:
    """Run :func:`executive.cli.tree.tree_command`, imported only now (it needs py_trees).

    Returns:
        0 once drawn.
    """
    from toolsmith.executive.cli.tree import tree_command

    return tree_command(args)


def _operator(args: argparse.Namespace) -> Operator:
    """The operator ``--operator [FILE]`` asks for (none: approve everything)."""
    from toolsmith.executive.operator import AutoApprove, InteractiveOperator, ScriptedOperator

    if args.operator is None:
        return AutoApprove()
    if args.operator == "":
        return InteractiveOperator()
    return ScriptedOperator.from_file(Path(args.operator))


def _prepare(args: argparse.Namespace) -> RunSetUp:
    """Read the scenario, the models and the operator script; check the seed.

    Raises:
        ScenarioError, PerceptionError, ExecutiveError: Bad input (the CLI exits 2).
        FileAccessError: The trace or its summary cannot be written (checked before the run).
    """
    from toolsmith.executive.behaviours.base import ExecutiveSettings
    from toolsmith.executive.errors import ExecutiveError
    from toolsmith.executive.live_scores import load_components
    from toolsmith.executive.trace import summary_path
    from toolsmith.perception.model_folder import DEFAULT_MODELS_DIR
    from toolsmith.worlds.files import check_output_file
    from toolsmith.worlds.scenario import DEFAULT_SCENARIO, load_scenario

    scenario = load_scenario(args.scenario or DEFAULT_SCENARIO)
    seed = scenario.seed if args.seed is None else args.seed
    if seed < 0:
        raise ExecutiveError(f"--seed: expected an integer >= 0, got {seed}")
    trace_path = Path(args.trace) if args.trace else default_trace_path(scenario.name, seed)
    check_output_file(trace_path, "--trace")
    check_output_file(summary_path(trace_path), "--trace (its summary)")
    components = load_components(Path(args.models) if args.models else DEFAULT_MODELS_DIR)
    settings = ExecutiveSettings(
        budget=args.budget,
        run_timeout_s=args.timeout,
        action_timeout_s=args.action_timeout,
        recoveries=args.recoveries,
        prior_jitter_m=args.prior_jitter,
        recovery_moves=not args.no_recovery_moves,
    )
    return RunSetUp(scenario, seed, components, settings, _operator(args), trace_path)


class RunSetUp(NamedTuple):
    """What a run needs, read and checked before the world is built."""

    scenario: Scenario
    seed: int
    components: ScoringComponents
    settings: ExecutiveSettings
    operator: Operator
    trace_path: Path


def _run(setup: RunSetUp, gui: bool, console: Console, stop: StopSignals) -> RunResult:
    """Run the scenario with the live view; write the trace's summary, even when stopped."""
    from toolsmith.executive.cli.run_view import LiveView, PausingOperator
    from toolsmith.executive.operator import InteractiveOperator
    from toolsmith.executive.runner import run_scenario
    from toolsmith.executive.trace import TraceWriter

    interactive = isinstance(setup.operator, InteractiveOperator)
    with contextlib.ExitStack() as stack:
        trace = stack.enter_context(TraceWriter(setup.trace_path))
        view = stack.enter_context(LiveView(console, setup.scenario.name, setup.seed))
        if isinstance(setup.operator, InteractiveOperator):
            # the operator turns Ctrl-C into an abort request itself
            stack.enter_context(setup.operator)
        result = run_scenario(
            setup.scenario,
            setup.components,
            setup.settings,
            PausingOperator(setup.operator, view.live) if interactive else setup.operator,
            trace,
            gui=gui,
            seed=setup.seed,
            on_tick=view.update,
            handle_interrupts=not interactive,
            trace_path=setup.trace_path,
        )
        summary = result.summary()
        if stop.received is not None:
            summary = {**summary, "complete": False}
            # The outcome's reason already says "interrupted (SIGTERM)" once the tree saw it;
            # only a signal it never saw needs saying here.
            if stop.received.name not in str(summary.get("reason", "")):
                summary["error"] = f"stopped by {stop.received.name}"
        trace.close(summary)
    return result


def run_command(args: argparse.Namespace) -> int:
    """Run a scenario; 0 when the task was done, 1 when not, 128 + N when stopped by signal N.

    Returns:
        The exit code.

    Raises:
        ScenarioError, PerceptionError, ExecutiveError: Bad input (the CLI exits 2).
    """
    from toolsmith.executive.cli.run_view import print_summary
    from toolsmith.executive.cli.tables import stdout_console

    setup = _prepare(args)
    console = stdout_console()
    with StopSignals() as stop:
        try:
            result = _run(setup, args.gui, console, stop)
        except KeyboardInterrupt:
            if stop.received is None:
                raise
            # A second stop signal: the run was cut short; the trace says so.
            print(f"toolsmith: stopped by {stop.received.name}", file=sys.stderr)
            return stop.exit_code()
    console.print()
    print_summary(console, result)
    if stop.received is not None:
        print(f"toolsmith: stopped by {stop.received.name}", file=sys.stderr)
        return stop.exit_code()
    return 0 if result.success else 1
