"""Scripted stand-ins for the robot and perception, for tick-by-tick executive tests.

Nothing here simulates physics: a :class:`ScriptedSkill` finishes after a fixed number of
physics steps with the result it was given, a :class:`ScriptedRobot` hands out such skills and
reports what a script says the world shows. They let the behaviours and the whole tree be ticked
without PyBullet; the physical runs are in ``test_run_scenarios.py``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import py_trees

from toolsmith.executive import blackboard_keys as keys
from toolsmith.executive.behaviours.base import ExecutiveSettings, RunClock, Services
from toolsmith.executive.behaviours.robot import told_props
from toolsmith.executive.live_scores import ScoringComponents
from toolsmith.executive.monitor import WorldFacts
from toolsmith.executive.operator import AutoApprove, Operator
from toolsmith.executive.plan_mapping import JOIN, PlanStep
from toolsmith.executive.runner import Runner
from toolsmith.executive.scenario_task import ScenarioTask, ground_scenario
from toolsmith.executive.trace import NullTrace, Trace
from toolsmith.executive.trees.run_tree import create_run_tree
from toolsmith.manipulation.skills.results import SkillResult
from toolsmith.perception.io.score_tables import SHAPE_OUTPUTS
from toolsmith.perception.lost_objects import KnownModels
from toolsmith.perception.material.data import MATERIAL_CLASSES
from toolsmith.perception.material.model import MaterialPrediction
from toolsmith.perception.point_cloud import TablePlane
from toolsmith.perception.prop_readings import PropReading
from toolsmith.perception.scene_object import SceneObject
from toolsmith.perception.segmentation import (
    Binding,
    DeclaredObject,
    ObjectCluster,
    SceneSegmentation,
    bind_clusters,
    declared_objects,
)
from toolsmith.worlds.camera import CameraFrame
from toolsmith.worlds.object_spec import GraspTool
from toolsmith.worlds.scenario import Scenario, load_scenario
from toolsmith.worlds.spectrometer import WAVELENGTHS_NM, SpectrumReading

DT = 1.0 / 240.0

HIT_SHAPE: dict[str, dict[str, float]] = {
    "yellow_foam": {"hit": 0.9},
    "metal_square": {"hit": 0.8},
    "screwdriver_small": {"handle": 0.9},
    "wood_long_endPoint": {"handle": 0.8},
}
"""Scripted shape scores of woodworking objects: foam and metal heads, screwdriver and stick."""

HIT_MATERIALS: dict[str, tuple[str, float]] = {
    "yellow_foam": ("wood", 0.9),  # misread: foam taken for wood, pierceable
    "metal_square": ("metal", 0.05),
    "screwdriver_small": ("plastic", 0.05),
    "wood_long_endPoint": ("wood", 0.05),
    "purple_block": ("wood", 0.05),
}
"""Scripted (material, p_pierceable): the foam head ranks first while the sensors are trusted."""


def blackboard() -> py_trees.blackboard.Client:
    """A client that may read and write every executive key (for setting up and checking)."""
    client = py_trees.blackboard.Client(name="test")
    for key in keys.DEFAULTS:
        client.register_key(key=key, access=keys.WRITE)
    return client


class ScriptedSkill:
    """Finishes after ``steps`` physics steps with ``result``; a cancel brakes in ``brake``."""

    def __init__(self, name: str, steps: int, result: SkillResult, brake: int = 10) -> None:
        self.name = name
        self.steps = steps
        self.brake = brake
        self._final = result
        self._done = 0
        self._stop_at: int | None = None
        self._result: SkillResult | None = None
        self.started = False
        self.cancelled = False

    def start(self) -> None:
        self.started = True

    def step(self, max_steps: int = 1) -> bool:
        assert self.started, "step before start"
        for _ in range(max_steps):
            if self._result is not None:
                break
            self._done += 1
            if self._stop_at is not None and self._done >= self._stop_at:
                self._result = SkillResult(
                    False, "cancelled while scripted", {}, 0.0, self.sim_time_s
                )
            elif self._done >= self.steps:
                self._result = self._final
        return self._result is not None

    def cancel(self) -> None:
        self.cancelled = True
        if self._stop_at is None:
            self._stop_at = self._done + self.brake

    @property
    def sim_time_s(self) -> float:
        return self._done * DT

    @property
    def result(self) -> SkillResult | None:
        return self._result


def ok(reason: str = "done", **measured: float) -> SkillResult:
    return SkillResult(True, reason, measured)


def failed(reason: str, **measured: float) -> SkillResult:
    return SkillResult(False, reason, measured)


@dataclass
class ScriptedRobot:
    """A robot whose skills and world reports come from a script.

    Attributes:
        outcomes: Step label -> (physics steps, result) of its skill, or a list of them, one
            per call in turn (the last repeats); a join that succeeds puts the pair in the
            hand, a use that succeeds makes the prop check pass.
        variants: The variant each skill was asked for, in order (label, variant).
        scan_fails: Objects whose scan misses (every offset).
        came_apart_on_use: Uses after which the tool has come apart.
        silent: Steps whose skill reports success while the world shows nothing of it.
        relocate_fails: Objects a recovery's move cannot pick up.
        believed: The scenes the skills were aimed at, in order (``believe``'s calls).
        believed_props: The prop readings the skills were aimed at, in the same order.
    """

    outcomes: dict[str, tuple[int, SkillResult] | list[tuple[int, SkillResult]]] = field(
        default_factory=dict
    )
    variants: list[tuple[str, int]] = field(default_factory=list)
    scan_fails: set[str] = field(default_factory=set)
    came_apart_on_use: set[str] = field(default_factory=set)
    silent: set[str] = field(default_factory=set)
    relocate_fails: set[str] = field(default_factory=set)
    held: tuple[str, str] | None = None
    passed: bool = False
    broken: bool = False
    skills: list[ScriptedSkill] = field(default_factory=list)
    log: list[str] = field(default_factory=list)
    believed: list[dict[str, SceneObject]] = field(default_factory=list)
    believed_props: list[dict[str, PropReading]] = field(default_factory=list)

    def capture(self) -> CameraFrame:
        self.log.append("capture")
        return CameraFrame(np.zeros((2, 2, 3), np.uint8), np.ones((2, 2)), np.eye(3), np.eye(4))

    def scan(self, name: str, target_m: tuple[float, float, float]) -> ScriptedSkill:
        self.log.append(f"scan {name} {target_m}")
        if name in self.scan_fails:
            return self._skill("scan", 30, failed("spectrometer not over it"))
        reading = SpectrumReading(WAVELENGTHS_NM, np.full(WAVELENGTHS_NM.shape, 0.5))
        return self._skill("scan", 30, SkillResult(True, "scanned", {}, spectrum=reading))

    def believe(
        self,
        scene: Mapping[str, SceneObject],
        support: TablePlane | None = None,
        props: Mapping[str, PropReading] | None = None,
    ) -> None:
        self.believed.append(dict(scene))
        self.believed_props.append(dict(props or {}))

    def skill(self, step: PlanStep, variant: int = 0) -> ScriptedSkill:
        self.log.append(step.label)
        self.variants.append((step.label, variant))
        scripted = self.outcomes.get(step.label, (48, ok()))
        if isinstance(scripted, list):
            calls = sum(1 for label, _ in self.variants if label == step.label)
            scripted = scripted[min(calls, len(scripted)) - 1]
        steps, result = scripted
        skill = _Reporting(self, step, step.kind, steps, result)
        self.skills.append(skill)
        return skill

    def release(self) -> ScriptedSkill:
        self.log.append("release")
        return _Releasing(self, 60)

    def relocate(self, name: str, xy_m: tuple[float, float]) -> ScriptedSkill:
        self.log.append(f"relocate {name} ({xy_m[0]:.2f}, {xy_m[1]:.2f})")
        result = failed(f"no grip on {name}") if name in self.relocate_fails else ok("moved")
        return self._skill("relocate", 72, result)

    def moved_to(self, name: str, xy_m: tuple[float, float]) -> None:
        self.log.append(f"moved_to {name}")

    def held_pair(self) -> tuple[str, str] | None:
        return None if self.broken else self.held

    def known_models(self) -> KnownModels:
        return KnownModels()

    def came_apart(self) -> bool:
        return self.broken

    def prop_check(self, action: str) -> bool | None:
        return self.passed

    def _skill(self, name: str, steps: int, result: SkillResult) -> ScriptedSkill:
        skill = ScriptedSkill(name, steps, result)
        self.skills.append(skill)
        return skill


class _Reporting(ScriptedSkill):
    """A join or use whose success changes what the scripted world reports."""

    def __init__(
        self, robot: ScriptedRobot, plan_step: PlanStep, name: str, steps: int, result: SkillResult
    ) -> None:
        super().__init__(name, steps, result)
        self.robot, self.plan_step = robot, plan_step

    def step(self, max_steps: int = 1) -> bool:
        done = super().step(max_steps)
        result = self.result
        label = self.plan_step.label
        if done and result is not None and not result.cancelled and label not in self.robot.silent:
            if self.plan_step.kind == JOIN and result.success:
                self.robot.held = (self.plan_step.action_part, self.plan_step.handle)
            elif self.plan_step.kind != JOIN:
                self.robot.passed = result.success
                self.robot.broken = label in self.robot.came_apart_on_use
        return done


class _Releasing(ScriptedSkill):
    """Empties the hand when it ends."""

    def __init__(self, robot: ScriptedRobot, steps: int) -> None:
        super().__init__("release", steps, ok("set down; arm home"))
        self.robot = robot

    def step(self, max_steps: int = 1) -> bool:
        done = super().step(max_steps)
        if done:
            self.robot.held, self.robot.broken = None, False
        return done


class RecordingTrace:
    """A trace that keeps its events in a list (``t_wall`` left out)."""

    def __init__(self) -> None:
        self.events: list[dict[str, object]] = []
        self.summary: dict[str, object] | None = None

    def emit(self, event: str, **fields: object) -> None:
        self.events.append({"event": event, **fields})

    def close(self, summary: Mapping[str, object]) -> None:
        self.summary = dict(summary)

    def of(self, event: str) -> list[dict[str, object]]:
        return [e for e in self.events if e["event"] == event]


def blob(centre: Sequence[float], size: float = 0.02, n: int = 40) -> np.ndarray:
    """A small seeded cloud around ``centre`` (m)."""
    rng = np.random.default_rng(int(1000 * abs(centre[0] + 2 * centre[1])))
    return np.asarray(centre) + rng.uniform(-size, size, (n, 3))


def segmenter_for(
    hidden: set[str] | None = None,
) -> Callable[[CameraFrame, Sequence[DeclaredObject]], SceneSegmentation]:
    """A segmenter that 'sees' every declared object (but ``hidden``) where it was declared."""

    def segment(frame: CameraFrame, declared: Sequence[DeclaredObject]) -> SceneSegmentation:
        bindings = {
            d.name: Binding(d.name, ObjectCluster(i, blob(d.position_m)), 0.0)
            for i, d in enumerate(declared)
            if d.name not in (hidden or set())
        }
        missing = tuple(d.name for d in declared if d.name in (hidden or set()))
        return SceneSegmentation(bindings, missing, ())

    return segment


def world_segmenter(
    places: Mapping[str, tuple[float, float, float]], sizes: Mapping[str, float]
) -> Callable[[CameraFrame, Sequence[DeclaredObject]], SceneSegmentation]:
    """A segmenter that sees a cube of ``sizes[name]`` at ``places[name]`` for every object and
    binds them with perception's own :func:`bind_clusters` (the names are not looked at);
    ``places`` may change between frames (an object moved)."""

    def segment(frame: CameraFrame, declared: Sequence[DeclaredObject]) -> SceneSegmentation:
        clusters = []
        for i, name in enumerate(sorted(places)):
            rng = np.random.default_rng(i)
            half = sizes[name] / 2
            points = np.asarray(places[name]) + rng.uniform(-half, half, (600, 3))
            clusters.append(ObjectCluster(i, points))
        return bind_clusters(clusters, declared)

    return segment


def prediction(material: str, p_pierceable: float = 0.05) -> MaterialPrediction:
    """A confident prediction of ``material``."""
    rest = 0.05 / (len(MATERIAL_CLASSES) - 1)
    probabilities = {c: (0.95 if c == material else rest) for c in MATERIAL_CLASSES}
    return MaterialPrediction(probabilities, material, 0.95, p_pierceable)


def scripted_components(
    shape: Mapping[str, Mapping[str, float]],
    materials: Mapping[str, tuple[str, float]],
    grasps: Mapping[str, int] | None = None,
) -> ScoringComponents:
    """Components that answer from tables by object name (0.05 for anything not given)."""

    def shape_of(obj: SceneObject) -> Mapping[str, float]:
        given = shape.get(obj.name, {})
        return {k: given.get(k, 0.05) for k in SHAPE_OUTPUTS}

    def material_of(obj: SceneObject) -> MaterialPrediction | None:
        if obj.spectrum is None:
            return None
        material, p_pierceable = materials.get(obj.name, ("plastic", 0.05))
        return prediction(material, p_pierceable)

    def grasps_of(obj: SceneObject, jaws: GraspTool, viewpoint: object, support: object) -> int:
        return (grasps or {}).get(obj.name, 0)

    return ScoringComponents(material_of, shape_of, grasps_of)


def small_scenario(base: str, keep: Sequence[str]) -> Scenario:
    """The built-in scenario ``base`` with only the objects ``keep`` (their own poses)."""
    scenario = load_scenario(base)
    objects = tuple(o for o in scenario.objects if o.name in keep)
    return Scenario(
        f"{scenario.name}-small",
        scenario.domain,
        scenario.task,
        objects,
        scenario.props,
        scenario.seed,
    )


def scripted_services(
    scenario: Scenario,
    robot: ScriptedRobot,
    components: ScoringComponents,
    settings: ExecutiveSettings | None = None,
    operator: Operator | None = None,
    trace: Trace | None = None,
    magnets: Mapping[str, int] | None = None,
    jaws: GraspTool | None = None,
    hidden: set[str] | None = None,
) -> Services:
    """The services of a run over a scripted robot, with the scenario's real grounded task."""
    grounded: ScenarioTask = ground_scenario(scenario)
    facts = WorldFacts(
        grounded.task,
        grounded.binding,
        robot.held_pair,
        robot.prop_check,
        frozenset({scenario.task.tool}),
    )
    return Services(
        settings=settings or ExecutiveSettings(),
        grounded=grounded,
        declared=declared_objects(scenario),
        robot=robot,
        segmenter=segmenter_for(hidden),
        components=components,
        world_facts=facts,
        operator=operator or AutoApprove(),
        trace=trace or NullTrace(),
        clock=RunClock(),
        magnets=dict(magnets or {}),
        jaws=jaws,
        props=told_props(scenario),
    )


HIT_OBJECTS = ("metal_square", "wood_long_endPoint", "yellow_foam", "screwdriver_small")
"""The four woodworking objects of the scripted hit runs (the foam head ranks first)."""

HIT_MAGNETS = {"metal_square": 1, "wood_long_endPoint": 1}
"""Their declared magnets."""

FOAM_JOIN = "(join-hit yellow_foam screwdriver_small)"
"""The first plan's join in a scripted hit run."""

HIT_USE = "(hit nail1 wood-block)"
"""Every plan's use in a scripted hit run."""


def hit_scenario() -> Scenario:
    """The woodworking-hit-nail scenario cut down to :data:`HIT_OBJECTS`."""
    return small_scenario("woodworking-hit-nail", HIT_OBJECTS)


def run_hit(
    robot: ScriptedRobot,
    settings: ExecutiveSettings | None = None,
    segmenter: Callable[[CameraFrame, Sequence[DeclaredObject]], SceneSegmentation] | None = None,
    declared: Sequence[DeclaredObject] | None = None,
) -> tuple[Runner, RecordingTrace]:
    """Run the tree to its end over ``robot`` in :func:`hit_scenario`, with scripted scores.

    ``segmenter`` and ``declared`` replace the scripted view and what the robot is told.
    """
    trace = RecordingTrace()
    services = scripted_services(
        hit_scenario(),
        robot,
        scripted_components(HIT_SHAPE, HIT_MATERIALS),
        settings=settings,
        trace=trace,
        magnets=HIT_MAGNETS,
    )
    if segmenter is not None:
        services.segmenter = segmenter
    if declared is not None:
        services.declared = tuple(declared)
    keys.reset_blackboard(services.grounded.task.initial_state)
    runner = Runner(create_run_tree(), services)
    runner.run()
    return runner, trace
