"""Physics-verified suite scenes: join and use every attachable pair, keep scenes with one tool.

A drawn scene (:func:`worlds.suites.generate_scene`) is verified by running, each in a fresh
DIRECT world, the join and (when the join holds) the use of its designated pair and of every
other ordered pair the static rules let attach (:func:`worlds.suites.attachable_pairs`). The
scene is accepted when exactly one pair succeeds, the designated one, the camera sees the
designated parts (the executive plans only with what it perceives; a part hidden behind a taller
one could never be chosen on its score), and the designated pair also succeeds in a world left
to settle :data:`SETTLE_CHECK_S` first (a run's later attempt starts from a world that has
settled longer, and a construction on the edge of working must not be designated); otherwise
the builder redraws it (a bounded number of seeded attempts). For an adaptability scene (a task
either of two tools achieves) every attachable pair is also tried as the other tool, and the
scene is kept only when the designated pair, as the designated tool, is the one construction
that works. Pairs run over a process pool; the pool's workers read the scene from its JSON
file, so nothing unpicklable crosses processes.
"""

from __future__ import annotations

import json
import logging
import multiprocessing
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from toolsmith.executive.lab.json_files import write_json_atomic
from toolsmith.executive.lab.progress import SceneEvent
from toolsmith.planner.construction import Outcome
from toolsmith.worlds.catalogue import load_catalogue
from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.scenario import Construction, Scenario, load_scenario
from toolsmith.worlds.suites import (
    EXCLUDE_RIVALS,
    SuiteSpec,
    attachable_pairs,
    designated_tool,
    generate_scene,
    scenario_json,
    scene_name,
)

logger = logging.getLogger(__name__)

OUTCOMES = (Outcome.ATTACH_FAILED, Outcome.USE_FAILED, Outcome.SUCCESS)
"""A pair's outcome: its join did not hold, its use failed, or the tool worked (no veto here)."""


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
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
        yield pool


BuildEvent = SceneEvent
"""Progress of a suite build; kinds: ``pair`` (a pair verified), ``rejected`` (a drawn scene was
redrawn), ``scene`` (a scene accepted and written), ``skipped`` (already written or given up),
``failed`` (no draw accepted within the attempts)."""


BuildCallback = Callable[[BuildEvent], None]


@dataclass(frozen=True)
class BuildConfig:
    """What ``suite build`` builds.

    Attributes:
        suite: The suite.
        tools: The tools to build scenes for (a subset of ``suite.tools``).
        per_tool: Scenes per tool.
        seed: The suite seed.
        out: The folder the scene, verification and manifest files go to.
        jobs: Worker processes for the pairs.
        max_attempts: Draws per scene before it is given up.
    """

    suite: SuiteSpec
    tools: tuple[str, ...]
    per_tool: int
    seed: int
    out: Path
    jobs: int = 1
    max_attempts: int = 8

    def __post_init__(self) -> None:
        """Check counts and tools.

        Raises:
            ValueError: Naming the field.
        """
        unknown = [t for t in self.tools if t not in self.suite.tools]
        if unknown:
            raise ValueError(f"tools: unknown {', '.join(unknown)} "
                             f"(valid: {', '.join(self.suite.tools)})")  # fmt: skip
        for name in ("per_tool", "jobs", "max_attempts"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name}: expected >= 1, got {getattr(self, name)}")


def build_suite(config: BuildConfig, on_event: BuildCallback | None = None) -> dict[str, Any]:
    """Build the suite's scenes into ``config.out`` and write its manifest.

    Scenes whose scenario and verification files both exist are skipped, so an interrupted
    build resumes. Each scene file is written only once its verification accepted it.

    Returns:
        The manifest (also written to ``manifest.json``).
    """
    emit = on_event or (lambda event: None)
    config.out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    entries = []
    with pair_pool(config.jobs) as pool:
        for tool in config.tools:
            for index in range(config.per_tool):
                entries.append(_build_scene(config, tool, index, pool, emit))
    manifest = {
        "suite": config.suite.name,
        "seed": config.seed,
        "tools": list(config.tools),
        "per_tool": config.per_tool,
        "objects": config.suite.objects,
        "scenes": entries,
        "accepted": sum(1 for e in entries if e["accepted"]),
        "seconds": round(time.perf_counter() - started, 3),
    }
    write_json_atomic(config.out / "manifest.json", manifest)
    work = config.out / ".work"
    if work.is_dir() and not any(work.iterdir()):
        work.rmdir()
    return manifest


def _build_scene(
    config: BuildConfig, tool: str, index: int, pool: Executor | None, emit: BuildCallback
) -> dict[str, Any]:
    """Draw, verify and write one scene (or skip it when written); return its manifest entry.

    A scene no draw was accepted for gets ``<name>.rejected.json`` (every draw's reason); a
    later build with no more attempts skips it, one with more draws the attempts after those.
    """
    name = scene_name(config.suite.name, tool, index)
    scene_file = config.out / f"{name}.json"
    check_file = config.out / f"{name}.verification.json"
    rejected_file = config.out / f"{name}.rejected.json"
    entry: dict[str, Any] = {"scenario": name, "tool": designated_tool(config.suite, tool, index),
                             "file": scene_file.name, "verification": check_file.name}  # fmt: skip
    if config.suite.adapt:
        entry["task"] = tool
    if scene_file.is_file() and check_file.is_file():
        previous = json.loads(check_file.read_text(encoding="utf-8"))
        emit(BuildEvent("skipped", name, "already written"))
        return {**entry, **_summary(previous), "resumed": True}
    rejections: list[str] = []
    excluded: set[str] = set()
    if rejected_file.is_file():
        earlier = json.loads(rejected_file.read_text(encoding="utf-8"))
        rejections, excluded = list(earlier["rejections"]), set(earlier["excluded"])
        if len(rejections) >= config.max_attempts:
            emit(BuildEvent("skipped", name, f"no draw accepted in {len(rejections)} attempts"))
            return {**entry, "accepted": False, "attempts": len(rejections), "resumed": True}
    started = time.perf_counter()
    work = config.out / ".work"
    work.mkdir(exist_ok=True)
    catalogue = load_catalogue()
    for attempt in range(config.max_attempts):
        if attempt < len(rejections):
            continue  # drawn and rejected by an earlier build
        scene = generate_scene(config.suite, tool, index, config.seed, attempt, catalogue,
                               frozenset(excluded))  # fmt: skip
        draft = work / f"{name}.json"
        write_json_atomic(draft, scenario_json(scene))
        try:
            verification = verify_scene(load_scenario(draft), draft, pool, _pair_events(name, emit))
        except ScenarioError as exc:
            # The props' seeded items (rake blocks, say) can land on a distractor placed clear
            # of them under the placement world's seed: a draw that does not build is redrawn.
            rejections.append(f"attempt {attempt}: does not build: {exc}")
            emit(BuildEvent("rejected", name, rejections[-1]))
            continue
        if verification.accepted:
            document = {**verification.to_json(), "attempt": attempt,
                        "scene_seconds": round(time.perf_counter() - started, 3)}  # fmt: skip
            if excluded:
                document["excluded_distractors"] = sorted(excluded)
            write_json_atomic(check_file, document)
            draft.replace(scene_file)
            rejected_file.unlink(missing_ok=True)  # an earlier build's record of its draws
            for stale in stale_files(config.out, name):
                stale.unlink(missing_ok=True)  # moved aside by `suite verify`
            emit(BuildEvent("scene", name, verification.reason))
            return {**entry, **_summary(document), "resumed": False}
        rejections.append(f"attempt {attempt}: {verification.reason}")
        emit(BuildEvent("rejected", name, rejections[-1]))
        if tool in EXCLUDE_RIVALS:
            excluded |= rival_distractors(verification)
    emit(BuildEvent("failed", name, f"no draw accepted in {config.max_attempts} attempts"))
    seconds = round(time.perf_counter() - started, 3)
    write_json_atomic(rejected_file, {"scenario": name, "rejections": rejections,
                                      "excluded": sorted(excluded)})  # fmt: skip
    (work / f"{name}.json").unlink(missing_ok=True)  # the last rejected draft
    return {**entry, "accepted": False, "attempts": config.max_attempts, "resumed": False,
            "scene_seconds": seconds}  # fmt: skip


def stale_files(folder: Path, name: str) -> tuple[Path, Path]:
    """Where ``suite verify --update`` moves a scene's scenario and verification files aside."""
    return folder / f"{name}.stale.json", folder / f"{name}.verification.stale.json"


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


def _pair_events(name: str, emit: BuildCallback) -> PairCallback:
    """Return a pair callback that reports each outcome of scene ``name`` as a ``pair`` event."""

    def on_pair(outcome: PairOutcome) -> None:
        detail = f"{outcome.action_part} on {outcome.handle}: {outcome.outcome}"
        emit(BuildEvent("pair", name, detail))

    return on_pair


def _summary(document: dict[str, Any]) -> dict[str, Any]:
    """The manifest's view of a verification document."""
    return {
        "accepted": bool(document["accepted"]),
        "truth": document["designated"],
        "pairs_tried": len(document["pairs"]),
        "attempts": int(document.get("attempt", 0)) + 1,
        "seconds": document["seconds"],
        "scene_seconds": document.get("scene_seconds", document["seconds"]),
    }
