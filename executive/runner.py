"""Run a scenario: build the world and the tree, tick it to completion, trace every step.

:func:`run_scenario` builds the scenario's world (DIRECT unless ``gui``), its skill context and
spectrometer, grounds its PDDL task, and ticks the run tree of :mod:`executive.trees.run_tree`
until the root succeeds or fails. Between ticks the :class:`Runner` swaps in the subtree of a
newly published plan, and writes the trace: the tree at the start and after every swap, the
status changes of each tick (the behaviours add perception, scores, plans, attempts and
trajectories), and a summary at the end. Ctrl-C asks the tree to stop smoothly (a second one
interrupts at once). The result is a frozen :class:`RunResult`.
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType, MappingProxyType
from typing import TYPE_CHECKING

import py_trees

from toolsmith.executive import blackboard_keys as keys
from toolsmith.executive.behaviours.base import ExecutiveSettings, RunClock, Segmenter, Services
from toolsmith.executive.behaviours.records import (
    AttemptRecord,
    CurrentPlan,
    RunOutcome,
    SearchRecord,
    failed_count,
)
from toolsmith.executive.operator import AutoApprove, Operator
from toolsmith.executive.trace import NullTrace, Trace
from toolsmith.executive.trees.plan_tree import create_plan_tree
from toolsmith.executive.trees.run_tree import PLAN_SLOT, create_run_tree, find_selector

if TYPE_CHECKING:
    from toolsmith.executive.live_scores import ScoringComponents
    from toolsmith.worlds.scenario import Scenario

Status = py_trees.common.Status


@dataclass(frozen=True)
class RunResult:
    """How a run ended.

    Attributes:
        scenario: The scenario's name.
        seed: The world's seed.
        success: Whether the task was done.
        outcome: Why the run stopped (``success``, ``aborted``, ``budget``, ``exhausted``, ...).
        reason: One sentence for people.
        attempts: Every construction attempt, in order.
        nodes_expanded: Nodes expanded by every search.
        searches: Every search (and edited plan), in order: the per-attempt nodes and seconds.
        wall_s: Wall-clock time of the run, s.
        sim_s: Simulated time of the run, s.
        ticks: Ticks of the tree.
        phases: Wall time per phase (perceive, score, plan, join, use, replan), s.
        trace_path: The trace file, if one was written.
    """

    scenario: str
    seed: int
    success: bool
    outcome: str
    reason: str
    attempts: tuple[AttemptRecord, ...]
    nodes_expanded: int
    wall_s: float
    sim_s: float
    ticks: int
    searches: tuple[SearchRecord, ...] = ()
    phases: Mapping[str, float] = field(default_factory=dict)
    trace_path: Path | None = None

    @property
    def failed_attempts(self) -> int:
        """Attempts that did not succeed (vetoes included)."""
        return failed_count(self.attempts)

    def summary(self) -> dict[str, object]:
        """Return the trace's summary fields."""
        return {
            "scenario": self.scenario,
            "seed": self.seed,
            "success": self.success,
            "outcome": self.outcome,
            "reason": self.reason,
            "attempts": len(self.attempts),
            "failed_attempts": self.failed_attempts,
            "nodes_expanded": self.nodes_expanded,
            "wall_s": round(self.wall_s, 3),
            "sim_s": round(self.sim_s, 4),
            "ticks": self.ticks,
            "phases_wall_s": {k: round(v, 3) for k, v in sorted(self.phases.items())},
        }


@dataclass(frozen=True)
class RunView:
    """What the live view shows after a tick.

    Attributes:
        tick: The tick just done.
        running: The behaviour running deepest in the tree (the tip), or "".
        plan: The current plan, or None.
        attempts: The attempts so far.
        sim_s: Simulated time so far, s.
        wall_s: Wall time so far, s.
    """

    tick: int
    running: str
    plan: CurrentPlan | None
    attempts: tuple[AttemptRecord, ...]
    sim_s: float
    wall_s: float


def tree_dict(node: py_trees.behaviour.Behaviour) -> dict[str, object]:
    """Return a tree as nested ``{"name", "type", "children"}`` for the trace."""
    return {
        "name": node.name,
        "type": type(node).__name__,
        "children": [tree_dict(child) for child in node.children],
    }


class Runner:
    """Ticks a run tree to completion, swapping plan subtrees in and tracing each tick.

    Args:
        root: The run tree (not set up yet).
        services: The run's services, given to every behaviour's ``setup``.
        on_tick: Called with a :class:`RunView` after every tick.
        pace: Slow the ticks to real time (for watching the GUI).
    """

    def __init__(
        self,
        root: py_trees.behaviour.Behaviour,
        services: Services,
        on_tick: Callable[[RunView], None] | None = None,
        pace: bool = False,
    ) -> None:
        self.root = root
        self.services = services
        self.on_tick = on_tick
        self.pace = pace
        self.ticks = 0
        self._statuses: dict[str, str] = {}
        self._published = -1
        self._bb = py_trees.blackboard.Client(name="runner")
        for key in keys.DEFAULTS:
            self._bb.register_key(key=key, access=keys.READ)
        for node in root.iterate():
            node.setup(services=services)

    def run(self) -> Status:
        """Tick until the root succeeds or fails; return its status."""
        self.services.trace.emit("tree", tick=0, tree=tree_dict(self.root))
        while self.root.status not in (Status.SUCCESS, Status.FAILURE):
            self.step()
        return self.root.status

    def step(self) -> None:
        """Tick once, trace the status changes, swap in a new plan, report the view."""
        self.ticks += 1
        self.root.tick_once()
        changes = self._changes()
        if changes:
            self.services.trace.emit("tick", tick=self.ticks, changes=changes)
        self._swap()
        clock = self.services.clock
        if self.pace:
            time.sleep(max(0.0, clock.sim_s - clock.wall_s()))
        if self.on_tick is not None:
            tip = self.root.tip()
            self.on_tick(
                RunView(
                    self.ticks,
                    tip.name if tip is not None and tip.status == Status.RUNNING else "",
                    self._bb.get(keys.PLAN),
                    self._bb.get(keys.ATTEMPTS),
                    clock.sim_s,
                    clock.wall_s(),
                )
            )

    def _changes(self) -> dict[str, str]:
        """Return the behaviours whose status changed in this tick (name -> new status)."""
        now = {node.name: node.status.name for node in self.root.iterate()}
        changes = {n: s for n, s in now.items() if self._statuses.get(n, "INVALID") != s}
        self._statuses = now
        return changes

    def _swap(self) -> None:
        """Put the subtree of a newly published plan into the selector's plan slot."""
        plan: CurrentPlan | None = self._bb.get(keys.PLAN)
        if plan is None or plan.publication == self._published:
            return
        self._published = plan.publication
        subtree = create_plan_tree(plan)
        for node in subtree.iterate():
            node.setup(services=self.services)
        selector = find_selector(self.root)
        selector.replace_child(selector.children[PLAN_SLOT], subtree)
        self.services.trace.emit("tree", tick=self.ticks, tree=tree_dict(self.root))

    def result(self, scenario: str, seed: int, trace_path: Path | None) -> RunResult:
        """Return the run's result from the blackboard and the clocks."""
        outcome: RunOutcome | None = self._bb.get(keys.OUTCOME)
        success = self.root.status == Status.SUCCESS
        if outcome is None:
            outcome = RunOutcome("success", "done") if success else _failed_outcome(self.root)
        clock = self.services.clock
        return RunResult(
            scenario=scenario,
            seed=seed,
            success=success,
            outcome=outcome.kind,
            reason=outcome.reason,
            attempts=self._bb.get(keys.ATTEMPTS),
            nodes_expanded=self._bb.get(keys.EXPANDED),
            wall_s=clock.wall_s(),
            sim_s=clock.sim_s,
            ticks=self.ticks,
            searches=self._bb.get(keys.SEARCHES),
            phases=MappingProxyType(dict(clock.phases)),
            trace_path=trace_path,
        )


def _failed_outcome(root: py_trees.behaviour.Behaviour) -> RunOutcome:
    """Why a run failed that no guard stopped: the first failed behaviour's message."""
    for node in root.iterate():
        if node.status == Status.FAILURE and node.feedback_message and not node.children:
            return RunOutcome("failed", f"{node.name}: {node.feedback_message}")
    return RunOutcome("failed", "the task could not be done")


@contextmanager
def interrupts_stop(services: Services) -> Iterator[None]:
    """Turn the first Ctrl-C into a smooth stop (``services.interrupted``); the second raises."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        if services.interrupted:
            raise KeyboardInterrupt
        services.interrupted = True
        if signum != signal.SIGINT:  # a stop signal passed on by the command line
            services.interrupted_by = signal.Signals(signum).name

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def run_scenario(
    scenario: Scenario | str,
    components: ScoringComponents,
    settings: ExecutiveSettings | None = None,
    operator: Operator | None = None,
    trace: Trace | None = None,
    gui: bool = False,
    seed: int | None = None,
    segmenter: Segmenter | None = None,
    on_tick: Callable[[RunView], None] | None = None,
    handle_interrupts: bool = True,
    trace_path: Path | None = None,
) -> RunResult:
    """Run one scenario from perception to a finished (or abandoned) task.

    Args:
        scenario: A scenario, or a built-in name or scenario file.
        components: The perception components of the Score phase.
        settings: Timeouts, budget and search; default :class:`ExecutiveSettings`.
        operator: Reviews each construction; default :class:`AutoApprove`.
        trace: Where events go (the caller closes it with :meth:`RunResult.summary`).
        gui: Open PyBullet's GUI and pace the run to real time.
        seed: The world's seed; default the scenario's.
        segmenter: Camera frame -> named clusters; default perception's ``segment_scene``.
        on_tick: Called with the live view after every tick.
        handle_interrupts: Turn Ctrl-C into a smooth stop.
        trace_path: The trace file, recorded in the result.

    Raises:
        ScenarioError: A bad scenario.
        PlannerError: Its PDDL does not parse or ground.
    """
    from toolsmith.executive.behaviours.robot import build_services
    from toolsmith.worlds.scenario import load_scenario
    from toolsmith.worlds.world import World

    if isinstance(scenario, str):
        scenario = load_scenario(scenario)
    trace = trace if trace is not None else NullTrace()
    clock = RunClock()  # the run's wall time includes building the world
    with World.create(scenario, gui=gui, seed=seed) as world:
        services = build_services(
            world,
            components,
            settings or ExecutiveSettings(),
            operator or AutoApprove(),
            trace,
            segmenter,
            clock,
        )
        keys.reset_blackboard(services.grounded.task.initial_state)
        budget = services.settings.budget
        trace.emit("start", scenario=scenario.name, seed=world.seed, budget=budget)
        runner = Runner(create_run_tree(), services, on_tick, pace=gui)
        if handle_interrupts:
            with interrupts_stop(services):
                runner.run()
        else:
            runner.run()
        return runner.result(scenario.name, world.seed, trace_path)
