"""``toolsmith run``: a scenario from the table to a finished task, with a live view and a summary.

The live view (rich) shows the behaviour running now, the current plan and the attempts so far
with their scores and outcomes; the run ends with a summary (success, failed attempts, nodes
expanded, wall and simulated time, time per phase) and the trace's path. Exit code 0 when the
task was done, 1 when it could not be, 2 on bad input.
"""

from __future__ import annotations

import argparse
import contextlib
import time
from pathlib import Path
from typing import TYPE_CHECKING

from rich.console import Console, Group, RenderableType
from rich.live import Live
from rich.markup import escape
from rich.table import Table

from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.operator import (
    AutoApprove,
    Decision,
    InteractiveOperator,
    Operator,
    Proposal,
)
from toolsmith.planner.construction import Construction

if TYPE_CHECKING:
    from toolsmith.executive.behaviours.records import AttemptRecord
    from toolsmith.executive.runner import RunResult, RunView

DEFAULT_TRACE_DIR = Path("traces")
"""Where a run's trace goes without ``--trace``: ``traces/<scenario>-<seed>.jsonl``."""

REFRESH_S = 0.25
"""The live view is redrawn at most this often, s."""


def default_trace_path(scenario: str, seed: int) -> Path:
    """Return the default trace file of a run."""
    return DEFAULT_TRACE_DIR / f"{scenario}-{seed}.jsonl"


class LiveView:
    """The live view of a run: redrawn after a tick, at most every :data:`REFRESH_S`."""

    def __init__(self, console: Console, scenario: str, seed: int) -> None:
        self.console = console
        self.title = f"toolsmith run {scenario} (seed {seed})"
        self.live = Live(console=console, auto_refresh=False, transient=False)
        self._last = -REFRESH_S
        self._view: RunView | None = None

    def __enter__(self) -> LiveView:
        self.live.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._view is not None:
            self.live.update(self.render(self._view), refresh=True)
        self.live.stop()

    def update(self, view: RunView) -> None:
        """Redraw (throttled) with the state after a tick."""
        self._view = view
        now = time.perf_counter()
        if now - self._last < REFRESH_S:
            return
        self._last = now
        self.live.update(self.render(view), refresh=True)

    def render(self, view: RunView) -> RenderableType:
        """Return the view: header, running behaviour, plan, attempts."""
        header = (
            f"[bold]{escape(self.title)}[/]  tick {view.tick}  "
            f"sim {view.sim_s:.1f} s  wall {view.wall_s:.1f} s"
        )
        running = f"running: [cyan]{escape(view.running or '-')}[/]"
        plan = "plan: -"
        if view.plan is not None:
            steps = " -> ".join(s.label for s in view.plan.steps)
            plan = f"plan {view.plan.n}: {escape(steps)} ({_score(view.plan.construction)})"
        return Group(header, running, plan, attempts_table(view.attempts))


class PausingOperator:
    """An operator whose reviews stop the live view while a person answers."""

    def __init__(self, inner: Operator, live: Live) -> None:
        self.inner = inner
        self.live = live

    def review(self, proposal: Proposal) -> Decision:
        """Stop the live view, ask, start it again."""
        self.live.stop()
        try:
            return self.inner.review(proposal)
        finally:
            self.live.start()

    def abort_requested(self) -> bool:
        """Relay to the operator."""
        return self.inner.abort_requested()


def _score(construction: Construction | None) -> str:
    """Return a construction's score and trust in words (``-`` for a plan that builds nothing)."""
    return "-" if construction is None else construction.describe_score()


def attempts_table(attempts: tuple[AttemptRecord, ...]) -> Table:
    """Return the attempts as a table: number, tool, pair, score, outcome, reason."""
    table = Table(title="attempts", title_justify="left", expand=False)
    for column in ("n", "tool", "action part", "handle", "score", "outcome", "why"):
        table.add_column(column)
    for a in attempts:
        style = "red" if a.failed else "green"
        built = a.construction
        table.add_row(
            str(a.n),
            escape(built.tool),
            escape(built.action_part),
            escape(built.handle),
            _score(built),
            f"[{style}]{a.outcome.value}[/]",
            escape(a.reason[:80]),
        )
    return table


def print_summary(console: Console, result: RunResult) -> None:
    """Print the run's summary."""
    verdict = "[bold green]success[/]" if result.success else "[bold red]task not done[/]"
    console.print(f"{verdict}: {escape(result.reason)} ({result.outcome})")
    console.print(
        f"attempts: {len(result.attempts)} ({result.failed_attempts} failed); "
        f"nodes expanded: {result.nodes_expanded}"
    )
    phases = ", ".join(f"{k} {v:.1f} s" for k, v in sorted(result.phases.items()))
    console.print(
        f"time: {result.wall_s:.1f} s wall, {result.sim_s:.1f} s simulated "
        f"({result.ticks} ticks; {phases})"
    )
    if result.trace_path is not None:
        console.print(f"trace: {escape(str(result.trace_path))}")


def _operator(args: argparse.Namespace) -> Operator:
    """The operator ``--operator [FILE]`` asks for (none: approve everything)."""
    from toolsmith.executive.operator import ScriptedOperator

    if args.operator is None:
        return AutoApprove()
    if args.operator == "":
        return InteractiveOperator()
    return ScriptedOperator.from_file(Path(args.operator))


def run_command(args: argparse.Namespace) -> int:
    """Run a scenario; 0 when the task was done, 1 when not.

    Raises:
        ScenarioError, PerceptionError, ExecutiveError: Bad input (the CLI exits 2).
    """
    from toolsmith.executive.behaviours.base import ExecutiveSettings
    from toolsmith.executive.cli.perception import DEFAULT_MODELS
    from toolsmith.executive.live_scores import load_components
    from toolsmith.executive.runner import run_scenario
    from toolsmith.executive.trace import TraceWriter
    from toolsmith.worlds.scenario import DEFAULT_SCENARIO, load_scenario

    scenario = load_scenario(args.scenario or DEFAULT_SCENARIO)
    seed = scenario.seed if args.seed is None else args.seed
    if seed < 0:
        raise ExecutiveError(f"--seed: expected an integer >= 0, got {seed}")
    components = load_components(Path(args.models) if args.models else DEFAULT_MODELS)
    operator = _operator(args)
    trace_path = Path(args.trace) if args.trace else default_trace_path(scenario.name, seed)
    settings = ExecutiveSettings(
        budget=args.budget, run_timeout_s=args.timeout, action_timeout_s=args.action_timeout
    )
    console = Console()
    interactive = isinstance(operator, InteractiveOperator)
    with contextlib.ExitStack() as stack:
        trace = stack.enter_context(TraceWriter(trace_path))
        view = stack.enter_context(LiveView(console, scenario.name, seed))
        if isinstance(operator, InteractiveOperator):
            # the operator turns Ctrl-C into an abort request itself
            stack.enter_context(operator)
        result = run_scenario(
            scenario,
            components,
            settings,
            PausingOperator(operator, view.live) if interactive else operator,
            trace,
            gui=args.gui,
            seed=seed,
            on_tick=view.update,
            handle_interrupts=not interactive,
            trace_path=trace_path,
        )
        trace.close(result.summary())
    console.print()
    print_summary(console, result)
    return 0 if result.success else 1
