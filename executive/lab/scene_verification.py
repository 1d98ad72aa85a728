"""Truth by physics: every attachable pair of a scene joined and used in perturbed copies of it.

A drawn scene (:func:`worlds.suites.generate_scene`) has no designated answer. Its truth is found
by running, each in a fresh DIRECT world, the join and (when the join holds) the use of every
ordered pair the static rules let attach (:func:`worlds.suites.attachable_pairs`), as every tool
the task allows, in :data:`worlds.suites.COPIES` perturbed copies of the scene
(:func:`worlds.suites.perturbed_copy`). A pair *works* when it succeeds in at least
:data:`WORKS_MIN` of the 3 copies (:func:`works_needed`); its success rate is recorded. The
scene's truth is the set of its working pairs, any number of them; a scene is kept when at
least one pair works and is never redrawn to remove rivals. Every failed trial records why
(:func:`executive.failures.failure_cause`). Pairs run over a process pool; the workers read each
copy from its JSON file, so nothing unpicklable crosses processes.
"""

from __future__ import annotations

import logging
import math
import multiprocessing
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, Future
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from toolsmith.executive.failures import failure_cause
from toolsmith.planner.construction import Outcome
from toolsmith.worlds import suites
from toolsmith.worlds.catalogue import load_catalogue
from toolsmith.worlds.scenario import Construction, Scenario, load_scenario
from toolsmith.worlds.suites import attachable_pairs
from toolsmith.worlds.worker_pool import worker_pool

logger = logging.getLogger(__name__)

OUTCOMES = (Outcome.ATTACH_FAILED, Outcome.USE_FAILED, Outcome.SUCCESS)
"""A pair's outcome: its join did not hold, its use failed, or the tool worked."""

WORKS_MIN = 2
"""Successes a pair needs in a scene's :data:`worlds.suites.COPIES` = 3 copies."""


def works_needed(trials: int) -> int:
    """Return the successes a pair needs out of ``trials`` to work, in proportion.

    2 of 3; 1 of 1 for a scene of a retired fixed-pair suite, tried once in the scene itself.
    """
    return max(1, math.ceil(WORKS_MIN * trials / suites.COPIES - 1e-9))


@dataclass(frozen=True)
class PairOutcome:
    """What physics said about one ordered pair.

    Attributes:
        action_part: The part that does the work.
        handle: The part the arm holds.
        kind: The attachment kind the handle makes (pierce, grasp, magnetic).
        outcome: One of :data:`OUTCOMES`.
        tool: The tool-use action the pair was built and used for.
        join_reason: The join's reason.
        use_reason: The use's reason, or None when the join failed.
        measured: The join's and the use's measurements (``join.strength_n``,
            ``use.nail_depth_mm``, ...).
        seconds: Wall-clock time of the world build, join and use (s).
        sim_seconds: Simulated time of the join and use (s).
        copy: Which perturbed copy of the scene it ran in.
    """

    action_part: str
    handle: str
    kind: str
    outcome: Outcome
    tool: str
    join_reason: str
    use_reason: str | None
    measured: dict[str, float] = field(default_factory=dict)
    seconds: float = 0.0
    sim_seconds: float = 0.0
    copy: int = 0

    def __post_init__(self) -> None:
        """Check the outcome and store it as an :class:`Outcome` (a name is accepted).

        Raises:
            ValueError: On an outcome not in :data:`OUTCOMES`.
        """
        if self.outcome not in OUTCOMES:
            known = tuple(o.value for o in OUTCOMES)
            raise ValueError(f"outcome: expected one of {known}, got {self.outcome!r}")
        object.__setattr__(self, "outcome", Outcome(self.outcome))

    @property
    def construction(self) -> Construction:
        """The pair as a construction for its tool."""
        return Construction(self.action_part, self.handle, self.tool)

    @property
    def cause(self) -> str | None:
        """Why it failed (:func:`failure_cause`), None when it succeeded."""
        reason = self.use_reason if self.outcome is Outcome.USE_FAILED else self.join_reason
        return failure_cause(self.outcome, reason or "", self.sim_seconds)

    def to_json(self) -> dict[str, Any]:
        """Return the trial as the verification file records it."""
        return {
            "copy": self.copy,
            "outcome": self.outcome.value,
            "cause": self.cause,
            "kind": self.kind,
            "join_reason": self.join_reason,
            "use_reason": self.use_reason,
            "measured": self.measured,
            "seconds": round(self.seconds, 3),
            "sim_seconds": round(self.sim_seconds, 3),
        }


@dataclass(frozen=True)
class PairTruth:
    """One ordered pair, as one tool, tried in every copy of a scene.

    Attributes:
        construction: The pair and its tool.
        trials: Its trials, one per copy, in copy order.
    """

    construction: Construction
    trials: tuple[PairOutcome, ...]

    @property
    def successes(self) -> int:
        """How many trials succeeded."""
        return sum(t.outcome is Outcome.SUCCESS for t in self.trials)

    @property
    def success_rate(self) -> float:
        """Successes over trials."""
        return self.successes / len(self.trials) if self.trials else 0.0

    @property
    def works(self) -> bool:
        """Whether it succeeded in enough of its copies (:func:`works_needed`)."""
        return bool(self.trials) and self.successes >= works_needed(len(self.trials))

    def to_json(self) -> dict[str, Any]:
        """Return the pair's record in the verification file."""
        return {
            "tool": self.construction.tool,
            "action_part": self.construction.action_part,
            "handle": self.construction.handle,
            "works": self.works,
            "success_rate": round(self.success_rate, 4),
            "trials": [t.to_json() for t in self.trials],
        }


@dataclass(frozen=True)
class SceneVerification:
    """The truth of one scene.

    Attributes:
        scenario: The scene's name.
        copies: The copies' scenario files (names in the suite folder), in copy order.
        pairs: Every attachable pair as every tool the task allows, in
            :func:`attachable_pairs` order, tool by tool.
        accepted: Whether at least one pair works (every pair tried in every copy).
        reason: Why it was accepted or rejected, for people.
        seconds: Wall-clock time of the verification (s).
    """

    scenario: str
    copies: tuple[str, ...]
    pairs: tuple[PairTruth, ...]
    accepted: bool
    reason: str
    seconds: float

    @property
    def working(self) -> tuple[PairTruth, ...]:
        """The pairs that work, best success rate first (ties in pair order)."""
        kept = [pair for pair in self.pairs if pair.works]
        return tuple(sorted(kept, key=lambda pair: -pair.success_rate))

    @property
    def trials(self) -> int:
        """How many trials ran."""
        return sum(len(pair.trials) for pair in self.pairs)

    def to_json(self) -> dict[str, Any]:
        """Return the verification file's document."""
        return {
            "scenario": self.scenario,
            "copies": list(self.copies),
            "works_min": works_needed(len(self.copies)) if self.copies else 1,
            "accepted": self.accepted,
            "reason": self.reason,
            "seconds": round(self.seconds, 3),
            "pairs": [pair.to_json() for pair in self.pairs],
        }


def verify_pair(
    scenario_file: str,
    action_part: str,
    handle: str,
    tool: str | None = None,
    settle_s: float = 0.0,
    copy: int = 0,
) -> PairOutcome:
    """Join ``action_part`` to ``handle`` in a fresh DIRECT world and use it when it holds.

    Args:
        scenario_file: The scene's scenario JSON (a path, so that pool workers can read it).
        action_part: The action part's name.
        handle: The handle's name.
        tool: The tool-use action to build and use it for; default the scenario's task.
        settle_s: Simulated seconds the world is left idle (the arm holding home) first.
        copy: Which copy of its scene the file is, recorded with the outcome.

    Returns:
        The pair's outcome with the join's and the use's measurements.
    """
    from toolsmith.manipulation.skills.attachments import join_kind
    from toolsmith.manipulation.skills.context import SkillContext
    from toolsmith.manipulation.skills.join import JoinSkill
    from toolsmith.manipulation.skills.results import run_skill
    from toolsmith.manipulation.skills.use import UseSkill
    from toolsmith.worlds.world import TIME_STEP_S, World

    started = time.perf_counter()
    scenario = load_scenario(Path(scenario_file))
    tool = tool or scenario.task.tool
    with World.create(scenario) as world:
        ctx = SkillContext.from_world(world)
        world.step(round(settle_s / TIME_STEP_S))
        use = UseSkill(ctx, None, tool)
        joined = run_skill(JoinSkill(ctx, action_part, handle))
        measured = {f"join.{k}": v for k, v in joined.measured.items()}
        used = run_skill(use) if joined.success else None
        kind = join_kind(ctx.spec(handle))
    if used is not None:
        measured.update({f"use.{k}": v for k, v in used.measured.items()})
    if not joined.success:
        outcome = Outcome.ATTACH_FAILED
    else:
        outcome = Outcome.SUCCESS if used is not None and used.success else Outcome.USE_FAILED
    return PairOutcome(
        action_part,
        handle,
        kind,
        outcome,
        tool,
        joined.reason,
        used.reason if used is not None else None,
        measured,
        time.perf_counter() - started,
        joined.sim_time_s + (used.sim_time_s if used is not None else 0.0),
        copy,
    )


PairCallback = Callable[[PairOutcome], None]
"""Called after each trial's outcome is known."""


def verify_scene(
    scenario: Scenario,
    copy_files: Sequence[Path],
    pool: Executor | None = None,
    on_pair: PairCallback | None = None,
) -> SceneVerification:
    """Find a scene's truth: every attachable pair, as every tool of its task, in every copy.

    Copies run in order. After each, the scene is rejected at once when no pair can still
    reach :data:`WORKS_MIN` successes; otherwise every pair runs in every copy, so that each
    working pair's success rate is known.

    Args:
        scenario: The scene (its objects name the pairs).
        copy_files: The scene's perturbed copies as scenario JSON files, in copy order.
        pool: Runs :func:`verify_pair`; None runs trials here, one after another.
        on_pair: Progress callback.

    Returns:
        The verification, accepted when at least one pair works.
    """
    started = time.perf_counter()
    pairs = attachable_pairs(scenario.object_names, load_catalogue())
    constructions = [Construction(c.action_part, c.handle, tool) for tool in scenario.task.uses
                     for c in pairs]  # fmt: skip
    trials: dict[Construction, list[PairOutcome]] = {c: [] for c in constructions}
    copies = tuple(path.name for path in copy_files)
    needed = works_needed(len(copy_files))
    for index, path in enumerate(copy_files):
        for outcome in _run_copy(path, index, constructions, pool, on_pair):
            trials[outcome.construction].append(outcome)
        left = len(copy_files) - index - 1
        if not any(sum(t.outcome is Outcome.SUCCESS for t in done) + left >= needed
                   for done in trials.values()):  # fmt: skip
            break
    truths = tuple(PairTruth(c, tuple(trials[c])) for c in constructions)
    done = all(len(t.trials) == len(copy_files) for t in truths)
    working = [t for t in truths if t.works]
    accepted = bool(working) and done
    if not constructions:
        reason = "no pair the rules let attach"
    elif accepted:
        best = max(working, key=lambda t: t.success_rate)
        reason = (f"{len(working)} of {len(truths)} pairs work; best "
                  f"{best.construction.action_part} on {best.construction.handle} "
                  f"({best.construction.tool}, {best.successes}/{len(best.trials)})")  # fmt: skip
    else:
        reason = f"no pair works in {needed} of {len(copy_files)} copies ({len(truths)} tried)"
    return SceneVerification(scenario.name, copies, truths, accepted, reason,
                             time.perf_counter() - started)  # fmt: skip


def _run_copy(
    path: Path,
    index: int,
    constructions: Sequence[Construction],
    pool: Executor | None,
    on_pair: PairCallback | None,
) -> list[PairOutcome]:
    """Run every construction in one copy, in order."""
    done: list[PairOutcome] = []
    if pool is None:
        for c in constructions:
            done.append(verify_pair(str(path), c.action_part, c.handle, c.tool, 0.0, index))
            if on_pair is not None:
                on_pair(done[-1])
        return done
    futures: list[Future[PairOutcome]] = [
        pool.submit(verify_pair, str(path), c.action_part, c.handle, c.tool, 0.0, index)
        for c in constructions
    ]
    try:
        for future in futures:
            done.append(future.result())
            if on_pair is not None:
                on_pair(done[-1])
    finally:
        for future in futures:
            future.cancel()
    return done


@contextmanager
def pair_pool(jobs: int) -> Iterator[Executor | None]:
    """A process pool of ``jobs`` spawned workers, or None for one job (run in this process)."""
    if jobs <= 1:
        yield None
        return
    # Spawned, not forked: a forked child would inherit the parent's PyBullet state.
    # Its workers die with this process; an interrupt cancels the rest and kills them at once.
    context = multiprocessing.get_context("spawn")
    with worker_pool(jobs, context) as pool:
        yield pool
