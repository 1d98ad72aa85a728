"""What every executive behaviour shares: settings, the run's services and clocks, the base class.

Behaviours follow py_trees' lifecycle: ``__init__`` only names the behaviour and registers its
blackboard keys (a tree builds and renders without a simulator); ``setup(services=...)`` hands
it the run's :class:`Services` (the robot, perception components, planner settings, operator,
trace and clocks); ``initialise`` starts work; ``update`` does a bounded amount of work and
returns; ``terminate`` stops motion. Work per tick is bounded and deterministic (a number of
physics steps, one object, one search), so the same scenario and seed tick the same way.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar, Protocol

import py_trees

from toolsmith.executive.behaviours.records import AttemptRecord, CurrentPlan
from toolsmith.executive.blackboard_keys import ATTEMPTS, register
from toolsmith.executive.failures import classify
from toolsmith.planner.construction import Outcome
from toolsmith.planner.planning import SearchConfig
from toolsmith.planner.rankings import Ranking

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    from toolsmith.executive.live_scores import ScoringComponents
    from toolsmith.executive.monitor import WorldFacts
    from toolsmith.executive.operator import Operator
    from toolsmith.executive.plan_mapping import PlanStep
    from toolsmith.executive.scenario_task import ScenarioTask
    from toolsmith.executive.trace import Trace
    from toolsmith.manipulation.skills.results import Skill
    from toolsmith.perception.lost_objects import KnownModels
    from toolsmith.perception.point_cloud import TablePlane
    from toolsmith.perception.prop_readings import PropReading
    from toolsmith.perception.scene_object import SceneObject
    from toolsmith.perception.segmentation import DeclaredObject, SceneSegmentation
    from toolsmith.worlds.camera import CameraFrame
    from toolsmith.worlds.object_spec import GraspTool
    from toolsmith.worlds.props.registry import ToldProp

Status = py_trees.common.Status


RECOVERIES = 2
"""Times a plan is started again after an execution failure, by default (the issue's 2)."""

PRIOR_JITTER_M = 0.02
"""How far from its true place each object is declared to the robot, at most, by default (m)."""

BINDING_GATE_M = 0.08
"""Perception's binding gate (``perception.segmentation.SegmentationConfig.gate_m``, spelled out
so that the settings import no perception; a test keeps them equal): the told positions' jitter
stays below it."""


@dataclass(frozen=True)
class Robustness:
    """How a run copes with a world that is not as told (bench sim and run set these).

    Attributes:
        recoveries: :attr:`ExecutiveSettings.recoveries`.
        prior_jitter_m: :attr:`ExecutiveSettings.prior_jitter_m`.
        moves: :attr:`ExecutiveSettings.recovery_moves`.
    """

    recoveries: int = RECOVERIES
    prior_jitter_m: float = PRIOR_JITTER_M
    moves: bool = True


DEFAULT_ROBUSTNESS = Robustness()
"""The defaults: :data:`RECOVERIES` retries, :data:`PRIOR_JITTER_M` of jitter."""


@dataclass(frozen=True)
class ExecutiveSettings:
    """How the executive runs.

    Attributes:
        steps_per_tick: Physics steps a running skill advances per tick (24 = 0.1 s).
        action_timeout_s: Simulated time after which a skill is cancelled, s.
        run_timeout_s: Wall-clock time after which the run stops, s.
        budget: Failed attempts (vetoes included) after which the run stops; None: no cap.
        search: The planner's search configuration.
        escalate: Search the rejected constructions without trust when the trusted ones run out.
        ranking: A baseline ranking that replaces the feature score (:mod:`planner.rankings`);
            None for FGS's own.
        recoveries: Times a plan is started again, the skills trying another grasp, after an
            execution failure (no reach, a collision, no grip: :mod:`executive.failures`)
            before its pair counts as a failed attempt; 0 gives up on the first.
        prior_jitter_m: How far from the truth the robot is told each object lies: its declared
            position is moved by up to this much (m, uniformly over a disc, seeded by the
            world's seed), so that binding the camera's clusters to names is tested on every
            run; 0 tells the true positions.
        recovery_moves: Whether a recovery may move objects (an obstruction, a part out of
            reach, an object in a prop's area) before the plan starts again; without, it only
            takes the handle another way (and reports what lies in a prop's area).
    """

    steps_per_tick: int = 24
    action_timeout_s: float = 120.0
    run_timeout_s: float = 900.0
    budget: int | None = None
    search: SearchConfig = field(default_factory=SearchConfig)
    escalate: bool = True
    ranking: Ranking | None = None
    recoveries: int = RECOVERIES
    prior_jitter_m: float = PRIOR_JITTER_M
    recovery_moves: bool = True

    def __post_init__(self) -> None:
        """Check the limits."""
        if self.recoveries < 0:
            raise ValueError(f"recoveries must be >= 0, got {self.recoveries}")
        if not 0.0 <= self.prior_jitter_m < BINDING_GATE_M:
            raise ValueError(
                f"prior_jitter_m must be in [0, {BINDING_GATE_M}) m (the binding gate), "
                f"got {self.prior_jitter_m}"
            )
        if self.steps_per_tick < 1:
            raise ValueError(f"steps_per_tick must be >= 1, got {self.steps_per_tick}")
        if not (self.action_timeout_s > 0 and self.run_timeout_s > 0):
            raise ValueError("timeouts must be > 0 seconds")
        if self.budget is not None and self.budget < 1:
            raise ValueError(f"budget must be >= 1 failed attempt, got {self.budget}")


class Robot(Protocol):
    """The robot and world the behaviours act on (:class:`executive.behaviours.robot.SimRobot`)."""

    def capture(self) -> CameraFrame:
        """Return one RGB-D frame of the fixed camera."""
        ...

    def scan(self, name: str, target_m: tuple[float, float, float]) -> Skill:
        """Return a scan for object ``name`` over ``target_m``.

        ``target_m`` is (x, y) on the object's seen surface and z the top of it as seen, world
        frame, m.
        """
        ...

    def believe(
        self,
        scene: Mapping[str, SceneObject],
        support: TablePlane | None = None,
        props: Mapping[str, PropReading] | None = None,
    ) -> None:
        """Aim the skills made from now on at the objects as ``scene`` perceived them.

        ``support`` is the table plane the segmentation found; None keeps the one told before.
        ``props`` are the props' moving parts as the camera read them (kind -> reading); None
        keeps the readings given before.
        """
        ...

    def skill(self, step: PlanStep, variant: int = 0) -> Skill:
        """Return the skill that runs a physical plan step (a join or a use).

        ``variant`` > 0 asks for another way of doing it (another grasp of the handle), for a
        plan started again after an execution failure.
        """
        ...

    def release(self) -> Skill:
        """Return the skill that sets down whatever the hand holds and goes home."""
        ...

    def relocate(self, name: str, xy_m: tuple[float, float]) -> Skill:
        """Return the skill that moves object ``name`` to ``xy_m`` on the table, then home."""
        ...

    def moved_to(self, name: str, xy_m: tuple[float, float]) -> None:
        """Note that object ``name`` now lies at ``xy_m``: a later release puts it back there."""
        ...

    def held_pair(self) -> tuple[str, str] | None:
        """Return (action part, handle) of the joined, intact tool in the hand, or None."""
        ...

    def came_apart(self) -> bool:
        """Return whether the tool in the hand came apart."""
        ...

    def prop_check(self, action: str) -> bool | None:
        """Return whether the prop of tool-use ``action`` passes its check (None: no prop)."""
        ...

    def known_models(self) -> KnownModels:
        """Return the objects' models the robot knows and the turns they were last fitted at.

        A lost object is split off a neighbour's cluster by them (``look_again``).
        """
        ...


Segmenter = Callable[["CameraFrame", "Sequence[DeclaredObject]"], "SceneSegmentation"]
"""Camera frame and declared objects -> the perceived, named clusters."""


class RunClock:
    """Simulated time of the run, its wall time and the wall time spent in each phase.

    Args:
        wall: Seconds from an arbitrary origin (``time.perf_counter`` by default).
    """

    def __init__(self, wall: Callable[[], float] = time.perf_counter) -> None:
        self._wall = wall
        self._start = wall()
        self.sim_s = 0.0
        self.phases: dict[str, float] = {}

    def wall_s(self) -> float:
        """Return the seconds since the clock was made."""
        return self._wall() - self._start

    def add_sim(self, seconds: float) -> None:
        """Count ``seconds`` of simulated time."""
        self.sim_s += seconds

    @contextmanager
    def phase(self, name: str) -> Iterator[None]:
        """Add the wall time of the block to phase ``name`` (nothing for an empty name)."""
        start = self._wall()
        try:
            yield
        finally:
            if name:
                self.phases[name] = self.phases.get(name, 0.0) + self._wall() - start


@dataclass
class Services:
    """Everything a behaviour needs from the run, handed over by ``setup(services=...)``.

    Attributes:
        settings: Timeouts, budget, search.
        grounded: The scenario's grounded task and part binding.
        declared: The objects the robot is told are on the table.
        robot: The robot and world.
        segmenter: Camera frame -> named clusters.
        components: Material, shape and grasp components of the Score phase.
        world_facts: What the world reports of the task's facts.
        operator: Reviews proposals; may ask to abort.
        trace: Where events go.
        clock: Simulated and wall time.
        magnets: Declared magnets per object (from the catalogue specs).
        jaws: The jaws of the pliers or tongs on the table, if any.
        viewpoint: The camera's position (3,), world frame, m.
        props: The task's props as told to the robot: (kind, x, y), world frame, m.
        told_props: The task's props as told to the robot in full: kind, fixed pose and
            dimensions (what the camera's readings of their moving parts start from).
        interrupted: Set by the runner on Ctrl-C (or SIGTERM, SIGHUP): stop smoothly.
        interrupted_by: What asked to stop: ``Ctrl-C``, ``SIGTERM`` or ``SIGHUP``.
    """

    settings: ExecutiveSettings
    grounded: ScenarioTask
    declared: tuple[DeclaredObject, ...]
    robot: Robot
    segmenter: Segmenter
    components: ScoringComponents
    world_facts: WorldFacts
    operator: Operator
    trace: Trace
    clock: RunClock
    magnets: dict[str, int] = field(default_factory=dict)
    jaws: GraspTool | None = None
    viewpoint: NDArray[np.float64] | None = None
    props: tuple[tuple[str, float, float], ...] = ()
    told_props: tuple[ToldProp, ...] = ()
    interrupted: bool = False
    interrupted_by: str = "Ctrl-C"


class ExecutiveBehaviour(py_trees.behaviour.Behaviour):
    """A behaviour with registered blackboard keys, the run's services and phase timing.

    Subclasses set :attr:`phase`, :attr:`reads` and :attr:`writes` and implement :meth:`poll`
    (the body of ``update``).
    """

    phase: ClassVar[str] = ""
    reads: ClassVar[tuple[str, ...]] = ()
    writes: ClassVar[tuple[str, ...]] = ()

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.bb = register(self, self.reads, self.writes)
        self._services: Services | None = None

    def setup(self, **kwargs: object) -> None:
        """Take the run's services from ``services=``.

        Raises:
            KeyError: No ``services`` keyword was given.
        """
        services = kwargs.get("services")
        if not isinstance(services, Services):
            raise KeyError(f"{self.name}: setup needs services=Services(...), got {services!r}")
        self._services = services

    @property
    def services(self) -> Services:
        """The run's services (after ``setup``)."""
        if self._services is None:
            raise RuntimeError(f"{self.name}: setup(services=...) was not called")
        return self._services

    def current_phase(self) -> str:
        """The phase the work of this tick counts towards."""
        return self.phase

    def update(self) -> Status:
        """Run :meth:`poll`, timing it under the current phase."""
        with self.services.clock.phase(self.current_phase()):
            return self.poll()

    def poll(self) -> Status:
        """Do this tick's bounded work and return the status."""
        raise NotImplementedError(f"{type(self).__name__} has no poll")

    def record_attempt(
        self,
        plan: CurrentPlan,
        outcome: Outcome,
        reason: str,
        measured: Mapping[str, float] | None = None,
        kind: str = "",
    ) -> None:
        """Append ``plan``'s attempt to the blackboard and the trace (it must write ATTEMPTS).

        A plan that builds no tool is no construction attempt and is not recorded.

        Args:
            plan: The plan (its retries are the attempt's recoveries).
            outcome: How it ended.
            reason: Why, for people.
            measured: What the skills measured.
            kind: A failure's kind (:data:`executive.failures.KINDS`); by default it is
                classified from the outcome and the reason (empty for a success).
        """
        if plan.construction is None:
            return
        if not kind and outcome is not Outcome.SUCCESS:
            kind = classify(outcome, reason).kind
        clock = self.services.clock
        record = AttemptRecord(
            n=plan.n,
            construction=plan.construction,
            outcome=outcome,
            reason=reason,
            measured=measured or {},
            t_sim=clock.sim_s,
            t_wall=clock.wall_s(),
            op=plan.op,
            kind=kind,
            recoveries=plan.retry,
        )
        self.bb.set(ATTEMPTS, (*self.bb.get(ATTEMPTS), record))
        self.services.trace.emit("attempt", **record.event())
