"""The live view and the summary of ``toolsmith run``, drawn with rich.

The live view shows the behaviour running now, the current plan and the attempts so far with
their scores and outcomes; the summary gives success, failed attempts, nodes expanded, wall and
simulated time, time per phase, and the trace's path.
"""

from __future__ import annotations

import time
from collections import Counter
from typing import TYPE_CHECKING

from rich.console import Console, Group, RenderableType
from rich.live import Live
from rich.markup import escape
from rich.table import Table

from toolsmith.executive.cli.tables import TableData, to_rich
from toolsmith.executive.operator import Decision, Operator, Proposal

if TYPE_CHECKING:
    from toolsmith.executive.behaviours.records import AttemptRecord
    from toolsmith.executive.runner import RunResult, RunView
    from toolsmith.planner.construction import Construction

REFRESH_S = 0.25
"""The live view is redrawn at most this often, s."""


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
    """Return the attempts as a table: number, tool, pair, score, outcome, kind, retries, why.

    ``kind`` is what a failure says about the pair (rule, construction, execution, vetoed);
    ``retries`` how many times the plan was started again after an execution failure. Names,
    the score's words and the reason wrap within the console's width; the number and the
    outcome never do.
    """
    table = TableData(
        "attempts",
        ("n", "tool", "action part", "handle", "score", "outcome", "kind", "retries", "why"),
        keys=0,
        wrap=frozenset({"tool", "action part", "handle", "score", "why"}),
    )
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
            a.kind or "-",
            str(a.recoveries),
            escape(a.reason[:80]),
        )
    return to_rich(table)


def print_summary(console: Console, result: RunResult) -> None:
    """Print the run's summary."""
    verdict = "[bold green]success[/]" if result.success else "[bold red]task not done[/]"
    console.print(f"{verdict}: {escape(result.reason)} ({result.outcome})")
    from toolsmith.executive.failures import KINDS

    kinds = Counter(a.kind for a in result.attempts if a.failed)
    split = ", ".join(f"{kinds[k]} {k}" for k in KINDS if kinds[k])
    retries = sum(a.recoveries for a in result.attempts)
    console.print(
        f"attempts: {len(result.attempts)} ({result.failed_attempts} failed"
        f"{': ' + split if split else ''}); recoveries: {retries}; "
        f"nodes expanded: {result.nodes_expanded}"
    )
    phases = ", ".join(f"{k} {v:.1f} s" for k, v in sorted(result.phases.items()))
    console.print(
        f"time: {result.wall_s:.1f} s wall, {result.sim_s:.1f} s simulated "
        f"({result.ticks} ticks; {phases})"
    )
    if result.trace_path is not None:
        console.print(f"trace: {escape(str(result.trace_path))}")
