"""Physics verification of a suite scene: join and use every attachable pair, one tool must work.

A drawn scene (:func:`worlds.suites.generate_scene`) is verified by running, each in a fresh
DIRECT world, the join and (when the join holds) the use of its designated pair and of every
other ordered pair the static rules let attach (:func:`worlds.suites.attachable_pairs`). The
scene is accepted when exactly one pair succeeds, the designated one, the camera sees the
designated parts (the executive plans only with what it perceives; a part hidden behind a taller
one could never be chosen on its score), and the designated pair also succeeds in a world left
to settle :data:`SETTLE_CHECK_S` first (a run's later attempt starts from a world that has
settled longer, and a construction on the edge of working must not be designated). For an
adaptability scene (a task either of two tools achieves) every attachable pair is also tried as
the other tool, and the scene is kept only when the designated pair, as the designated tool, is
the one construction that works. Pairs run over a process pool; the pool's workers read the
scene from its JSON file, so nothing unpicklable crosses processes.
"""

from __future__ import annotations

import logging
import multiprocessing
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from toolsmith.planner.construction import Outcome
from toolsmith.worlds.catalogue import load_catalogue
from toolsmith.worlds.scenario import Construction, Scenario, load_scenario
from toolsmith.worlds.suites import attachable_pairs
from toolsmith.worlds.worker_pool import worker_pool

logger = logging.getLogger(__name__)

OUTCOMES = (Outcome.ATTACH_FAILED, Outcome.USE_FAILED, Outcome.SUCCESS)
"""A pair's outcome: its join did not hold, its use failed, or the tool worked."""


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

    def to_json(self, designated: bool) -> dict[str, Any]:
        """Return the record written to the verification file."""
        return {
            "action_part": self.action_part,
            "handle": self.handle,
            "tool": self.tool,
            "designated": designated,
            "kind": self.kind,
            "outcome": self.outcome.value,
            "join_reason": self.join_reason,
            "use_reason": self.use_reason,
            "measured": self.measured,
            "seconds": round(self.seconds, 3),
            "sim_seconds": round(self.sim_seconds, 3),
        }


@dataclass(frozen=True)
class SceneVerification:
    """The verification of one scene.

    Attributes:
        scenario: The scene's name.
        designated: The designated pair, with its tool.
        pairs: The outcome of every pair tried, designated first, then in
            :func:`attachable_pairs` order.
        accepted: Whether exactly the designated pair succeeded (and every pair was tried),
            also after the world settled.
        reason: Why it was accepted or rejected, for people.
        seconds: Wall-clock time of the verification (s).
        settled: The designated pair's outcome in a world left idle :data:`SETTLE_CHECK_S`
            first (None when the designated pair failed in the fresh world).
    """

    scenario: str
    designated: Construction
    pairs: tuple[PairOutcome, ...]
    accepted: bool
    reason: str
    seconds: float
    settled: PairOutcome | None = None

    def to_json(self) -> dict[str, Any]:
        """Return the verification file's document (``settled``: the settled-world check)."""
        document: dict[str, Any] = {
            "scenario": self.scenario,
            "designated": {
                "action_part": self.designated.action_part,
                "handle": self.designated.handle,
                "tool": self.designated.tool,
            },
            "accepted": self.accepted,
            "reason": self.reason,
            "seconds": round(self.seconds, 3),
            "pairs": [o.to_json(o.construction == self.designated) for o in self.pairs],
        }
        if self.settled is not None:
            document["settled"] = {**self.settled.to_json(True), "settle_s": SETTLE_CHECK_S}
        return document


def verify_pair(
    scenario_file: str,
    action_part: str,
    handle: str,
    tool: str | None = None,
    settle_s: float = 0.0,
) -> PairOutcome:
    """Join ``action_part`` to ``handle`` in a fresh DIRECT world and use it when it holds.

    Args:
        scenario_file: The scene's scenario JSON (a path, so that pool workers can read it).
        action_part: The action part's name.
        handle: The handle's name.
        tool: The tool-use action to build and use it for; default the scenario's task.
        settle_s: Simulated seconds the world is left idle (the arm holding home) first.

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
    )


SETTLE_CHECK_S = 10.0
"""The designated pair is verified again in a fresh world left idle this long first, s."""

PairCallback = Callable[[PairOutcome], None]
"""Called after each pair's outcome is known."""


def verify_scene(
    scenario: Scenario,
    scenario_file: Path,
    pool: Executor | None = None,
    on_pair: PairCallback | None = None,
) -> SceneVerification:
    """Verify a scene written to ``scenario_file``: the designated pair first, then the others.

    A scene whose designated parts the camera does not see (:func:`unseen_designated`) is
    rejected before any physics. The designated pair runs alone, then again in a world left
    idle :data:`SETTLE_CHECK_S` first; when either fails the scene is rejected at once. The other
    attachable pairs then run over ``pool`` (in this process when None), as every tool the task
    allows; the first of them that succeeds rejects the scene and the pairs not yet started are
    cancelled.

    Args:
        scenario: The scene, with ``truth`` its designated pair.
        scenario_file: The same scene as a scenario JSON file.
        pool: Runs :func:`verify_pair`; None runs pairs here, one after another.
        on_pair: Progress callback.

    Returns:
        The verification, accepted when exactly the designated pair succeeds.

    Raises:
        ValueError: When the scene has no designated pair.
    """
    if scenario.truth is None:
        raise ValueError(f"{scenario.name}: no designated pair (truth)")
    started = time.perf_counter()
    truth = scenario.truth
    designated = Construction(truth.action_part, truth.handle, truth.tool or scenario.task.tool)
    hidden = unseen_designated(scenario)
    if hidden:
        reason = f"designated {' and '.join(hidden)} not seen by the camera"
        return SceneVerification(scenario.name, designated, (), False, reason,
                                 time.perf_counter() - started)  # fmt: skip
    first = verify_pair(str(scenario_file), truth.action_part, truth.handle, designated.tool)
    outcomes = [first]
    if on_pair is not None:
        on_pair(first)
    if first.outcome is not Outcome.SUCCESS:
        reason = f"designated pair {first.outcome}: {first.use_reason or first.join_reason}"
        return SceneVerification(scenario.name, designated, (first,), False, reason,
                                 time.perf_counter() - started)  # fmt: skip
    settled = verify_pair(str(scenario_file), truth.action_part, truth.handle, designated.tool,
                          SETTLE_CHECK_S)  # fmt: skip
    if settled.outcome is not Outcome.SUCCESS:
        why = settled.use_reason or settled.join_reason
        reason = f"designated pair {settled.outcome} after the world settled {SETTLE_CHECK_S:g} s"
        return SceneVerification(scenario.name, designated, (first,), False, f"{reason}: {why}",
                                 time.perf_counter() - started, settled)  # fmt: skip
    pairs = attachable_pairs(scenario.object_names, load_catalogue())
    others = [Construction(c.action_part, c.handle, tool) for tool in scenario.task.uses
              for c in pairs]  # fmt: skip
    others = [c for c in others if c != designated]
    outcomes.extend(_run_others(scenario_file, others, pool, on_pair))
    rivals = [o for o in outcomes[1:] if o.outcome is Outcome.SUCCESS]
    accepted = not rivals and len(outcomes) == len(others) + 1
    if rivals:
        reason = f"{rivals[0].action_part} on {rivals[0].handle} works too"
        if scenario.task.adaptive:
            reason += f" (as the {rivals[0].tool} tool)"
    else:
        reason = f"only the designated pair works ({len(outcomes)} pairs tried)"
    return SceneVerification(scenario.name, designated, tuple(outcomes), accepted, reason,
                             time.perf_counter() - started, settled)  # fmt: skip


def unseen_designated(scenario: Scenario) -> list[str]:
    """Return the designated parts that the camera's segmentation does not find, in order.

    The scene is built in a DIRECT world and segmented as ``toolsmith run`` perceives it (one
    frame of the fixed camera, the declared objects).
    """
    from toolsmith.perception.segmentation import declared_objects, segment_scene
    from toolsmith.worlds.world import World

    if scenario.truth is None:
        return []
    with World.create(scenario) as world:
        segmentation = segment_scene(world.camera.capture(), declared_objects(scenario))
    seen = {obj.name for obj in segmentation.scene_objects()}
    parts = (scenario.truth.action_part, scenario.truth.handle)
    return [name for name in parts if name not in seen]


def _run_others(
    scenario_file: Path,
    pairs: list[Construction],
    pool: Executor | None,
    on_pair: PairCallback | None,
) -> list[PairOutcome]:
    """Run the pairs, in order of ``pairs``, stopping at the first success."""
    done: list[PairOutcome] = []
    if pool is None:
        for pair in pairs:
            done.append(verify_pair(str(scenario_file), pair.action_part, pair.handle, pair.tool))
            if on_pair is not None:
                on_pair(done[-1])
            if done[-1].outcome is Outcome.SUCCESS:
                break
        return done
    futures: list[Future[PairOutcome]] = [
        pool.submit(verify_pair, str(scenario_file), c.action_part, c.handle, c.tool) for c in pairs
    ]
    try:
        for future in futures:
            done.append(future.result())
            if on_pair is not None:
                on_pair(done[-1])
            if done[-1].outcome is Outcome.SUCCESS:
                break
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


def rival_distractors(verification: SceneVerification) -> set[str]:
    """Return the distractors of the rival constructions that worked besides the designated one.

    A rival's action part is left out, or its handle when the part is the designated one.
    """
    designated = {verification.designated.action_part, verification.designated.handle}
    out = set()
    for outcome in verification.pairs:
        if (
            outcome.outcome is not Outcome.SUCCESS
            or outcome.construction == verification.designated
        ):
            continue
        part = outcome.action_part
        out.add(part if part not in designated else outcome.handle)
    return out - designated
