"""The simulated robot the behaviours drive: a built world, its skill context and its camera.

:class:`SimRobot` is the :class:`~toolsmith.executive.behaviours.base.Robot` of a PyBullet
:class:`~worlds.world.World`: the camera's frames, the spectrometer scan, the join and use skills
of the plan's physical steps, the release skill of plan repair, and what the world reports (the
tool in the hand, the props' checks). It remembers every object's pose when it was made, where
the release skill puts the parts back. :func:`build_services` assembles a run's services
around it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np

from toolsmith.executive.behaviours.base import ExecutiveSettings, RunClock, Segmenter, Services
from toolsmith.executive.estimates import Estimator
from toolsmith.executive.monitor import WorldFacts
from toolsmith.executive.plan_mapping import JOIN, USE, PlanStep
from toolsmith.executive.scenario_task import ground_scenario
from toolsmith.manipulation.skills import (
    Frame,
    JoinSkill,
    ReleaseSkill,
    ScanSkill,
    SkillConfig,
    SkillContext,
    UseSkill,
)
from toolsmith.manipulation.skills.prop_estimate import PropEstimate
from toolsmith.manipulation.skills.relocate import RelocateSkill
from toolsmith.manipulation.skills.results import Skill
from toolsmith.manipulation.skills.use import TASK_PROPS
from toolsmith.worlds.camera import CameraFrame
from toolsmith.worlds.object_spec import GraspTool
from toolsmith.worlds.props.registry import told_params
from toolsmith.worlds.spectrometer import LyingSpectrometer, Spectrometer, SpectrumSensor
from toolsmith.worlds.world import World

if TYPE_CHECKING:
    from toolsmith.executive.live_scores import ScoringComponents
    from toolsmith.executive.operator import Operator
    from toolsmith.executive.trace import Trace
    from toolsmith.perception.lost_objects import KnownModels
    from toolsmith.perception.point_cloud import TablePlane
    from toolsmith.perception.prop_readings import PropReading
    from toolsmith.perception.scene_object import SceneObject
    from toolsmith.perception.segmentation import DeclaredObject
    from toolsmith.worlds.scenario import Scenario


class SimRobot:
    """The Panda, camera and props of a world.

    Args:
        world: The built world.
        ctx: Its skill context (with a spectrometer for scans).
    """

    def __init__(
        self, world: World, ctx: SkillContext, told_yaws: Mapping[str, float] | None = None
    ) -> None:
        self.world = world
        self.ctx = ctx
        ctx.aim_at_truth = False  # the executive acts on what the camera saw, never the truth
        self.estimator = Estimator(ctx.specs, told_yaws or {})
        self.scene: Mapping[str, SceneObject] = MappingProxyType({})
        self.support: TablePlane | None = None
        self.props: Mapping[str, PropReading] = MappingProxyType({})
        self.seen_at: dict[str, Frame] = {}
        self.moved: dict[str, Frame] = {}

    def known_models(self) -> KnownModels:
        """Return the models of the world's objects and the turns they were last fitted at."""
        return self.estimator.known(self.ctx.bodies)

    def capture(self) -> CameraFrame:
        """Return one frame of the fixed RGB-D camera."""
        return self.world.camera.capture()

    def scan(self, name: str, target_m: tuple[float, float, float]) -> Skill:
        """Return a spectrometer scan for ``name`` over ``target_m`` (from the camera's cloud)."""
        return ScanSkill(self.ctx, name, target_m)

    def believe(
        self,
        scene: Mapping[str, SceneObject],
        support: TablePlane | None = None,
        props: Mapping[str, PropReading] | None = None,
    ) -> None:
        """Aim the skills from now on at the objects as ``scene`` shows them (the latest look).

        ``support`` is the table plane the segmentation found; None keeps the one told before
        (the table does not move). ``props`` are the props' moving parts as the latest frame
        showed them (kind -> reading); None keeps the readings given before.
        """
        self.scene = scene
        if support is not None:
            self.support = support
        if props is not None:
            self.props = props

    def _aim(self, *names: str) -> None:
        """Give the skills the estimates of ``names`` (those perceived) and of nothing else.

        An object gets none when the camera never bound it, the latest frame did not show it, or
        its model fits too few of its points (:meth:`Estimator.why_not`); a skill acting on it
        then fails with "X is not perceived (why)", an execution failure (the robot looks again
        and retries), never aiming at the simulator's truth (``SkillContext.aim_at_truth``).
        """
        self.ctx.estimates.clear()
        self.ctx.unseen.clear()
        for name in names:
            obj = self.scene.get(name)
            if obj is None:
                self.ctx.unseen[name] = "the camera has not found it"
            elif not obj.in_view:
                self.ctx.unseen[name] = "not in the latest camera frame"
            elif (why := self.estimator.why_not(obj)) is not None:
                self.ctx.unseen[name] = why
            else:
                estimate = self.estimator.estimate(obj, self.support)
                self.ctx.estimates[name] = estimate
                self.seen_at[name] = estimate.frame
                self.moved.pop(name, None)  # seen since it was moved: put back where seen

    def _aim_props(self) -> None:
        """Give the skills the props' moving parts as the camera read them, and nothing else.

        A prop whose moving part is read (the nail head, the screw slot, the egg) gets no
        estimate when no frame read it, or the latest did not show it well enough; a use
        acting on it then fails with "the nail is not perceived (why)", an execution failure,
        never aiming at the simulator's truth. The other props' targets are their fixed bodies,
        told to the robot.
        """
        from toolsmith.perception.prop_readings import READABLE

        self.ctx.prop_estimates.clear()
        self.ctx.props_unseen.clear()
        for prop in self.ctx.props:
            if prop.kind not in READABLE:
                continue
            reading = self.props.get(prop.kind)
            if reading is None:
                self.ctx.props_unseen[prop.kind] = "the camera has not read it"
            elif reading.target_m is None:
                self.ctx.props_unseen[prop.kind] = reading.why_not or "not read"
            else:
                estimate = PropEstimate(prop.kind, reading.target_m, reading.slot_yaw_rad)
                self.ctx.prop_estimates[prop.kind] = estimate

    def skill(self, step: PlanStep, variant: int = 0) -> Skill:
        """Return the join or use skill of a physical step, aimed at the believed scene.

        Args:
            step: The step.
            variant: The join's way of taking the handle (0 the usual; a retry's later ones).
                The use has one way: it uses the tool as the join left it in the hand.

        Raises:
            ValueError: The step is symbolic.
        """
        if step.kind == JOIN:
            self._aim(step.action_part, step.handle)
            return JoinSkill(self.ctx, step.action_part, step.handle, variant)
        if step.kind == USE:
            self._aim_props()
            return UseSkill(self.ctx, None, step.tool)
        raise ValueError(f"{step.label}: a {step.kind} step has no skill")

    def release(self) -> Skill:
        """Return the skill that sets down what the hand holds and goes home.

        A part goes back where it was seen before the hand took it (the estimate the skill was
        aimed at), or where a recovery moved it.
        """
        return ReleaseSkill(self.ctx, {**self.seen_at, **self.moved})

    def relocate(self, name: str, xy_m: tuple[float, float]) -> Skill:
        """Return the skill that moves ``name`` to ``xy_m`` (a recovery's move), then home."""
        self._aim(name)
        return RelocateSkill(self.ctx, name, xy_m)

    def moved_to(self, name: str, xy_m: tuple[float, float]) -> None:
        """From now on the release sets ``name`` down at ``xy_m``, not where it lay at first.

        It keeps the height and turn it was seen with before the move.
        """
        position, rotation = self.seen_at[name]
        self.moved[name] = (np.array([xy_m[0], xy_m[1], float(position[2])]), rotation)

    def held_pair(self) -> tuple[str, str] | None:
        """Return (action part, handle) of the joined, intact tool in the hand, or None."""
        held = self.ctx.held
        if held is None or held.join is None or held.broken is not None:
            return None
        return held.join.part_name, held.handle_name

    def came_apart(self) -> bool:
        """Return whether the tool in the hand came apart."""
        held = self.ctx.held
        return held is not None and held.broken is not None

    def prop_check(self, action: str) -> bool | None:
        """Return whether the prop of ``action`` passes its physical check (None: no prop)."""
        kind = TASK_PROPS.get(action)
        for prop in self.ctx.props:
            if prop.kind == kind:
                return bool(prop.check().success)
        return None

    def use_actions(self) -> frozenset[str]:
        """The tool-use actions whose prop is in this world."""
        kinds = {prop.kind for prop in self.ctx.props}
        return frozenset(a for a, kind in TASK_PROPS.items() if kind in kinds)

    def magnets(self) -> dict[str, int]:
        """Declared magnets per object (from the catalogue specs; not sensed).

        An object among the scenario's ``faults.undeclared_magnets`` is declared with none,
        although its magnets are still in the world and still attach.
        """
        hidden = set(self.world.scenario.faults.undeclared_magnets)
        return {
            name: 0 if name in hidden else len(spec.magnets)
            for name, spec in self.ctx.specs.items()
        }

    def jaws(self) -> GraspTool | None:
        """The jaws of the first pliers or tongs on the table, if any."""
        for spec in self.ctx.specs.values():
            if spec.grasp_tool is not None:
                return spec.grasp_tool
        return None


def told_positions(
    declared: tuple[DeclaredObject, ...], jitter_m: float, seed: int
) -> tuple[DeclaredObject, ...]:
    """Return the declared objects each moved by up to ``jitter_m`` (uniform over a disc).

    What the robot is told is a prior, not the truth: the camera's clusters are bound to the
    names by it (:func:`~toolsmith.perception.segmentation.bind_clusters`, 8 cm gate), and every
    later frame by the last one seen.

    Args:
        declared: The scenario's objects at their true positions.
        jitter_m: The largest offset, m (0: the true positions).
        seed: Seeds the offsets (the world's seed: a run is reproducible).
    """
    if jitter_m == 0.0:
        return declared
    rng = np.random.default_rng([seed, 4099])
    out = []
    for obj in declared:
        radius = jitter_m * math.sqrt(float(rng.uniform()))
        angle = float(rng.uniform(0.0, 2.0 * math.pi))
        x, y, z = obj.position_m
        moved = (x + radius * math.cos(angle), y + radius * math.sin(angle), z)
        out.append(dataclasses.replace(obj, position_m=moved))
    return tuple(out)


PRIOR_JITTER_RAD = math.radians(15.0)
"""The largest error of the turn the robot is told of each object, when positions are jittered."""


def told_yaws(scenario: Scenario, jitter_m: float, seed: int) -> dict[str, float]:
    """Return each object's turn about the vertical as the robot is told it (rad).

    Only a prior: it breaks the tie between model fits that look alike both ways round
    (:class:`~toolsmith.executive.estimates.Estimator`). Off by up to :data:`PRIOR_JITTER_RAD`
    (uniform, seeded by the world's seed) when ``jitter_m`` > 0, as the told positions are.
    """
    rng = np.random.default_rng([seed, 4111])
    told = {}
    for obj in scenario.objects:
        x, y, z, w = obj.pose.quaternion
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        jitter = float(rng.uniform(-PRIOR_JITTER_RAD, PRIOR_JITTER_RAD)) if jitter_m else 0.0
        told[obj.name] = yaw + jitter
    return told


def told_props(scenario: Scenario) -> tuple[tuple[str, float, float], ...]:
    """Return the task's props as the robot is told them: (kind, x, y), m (the task names them)."""
    return tuple(
        (prop.kind, float(prop.pose.position[0]), float(prop.pose.position[1]))
        for prop in scenario.props
    )


def build_services(
    world: World,
    components: ScoringComponents,
    settings: ExecutiveSettings,
    operator: Operator,
    trace: Trace,
    segmenter: Segmenter | None,
    clock: RunClock,
) -> Services:
    """Return the services of a run in ``world``: robot, task, perception, world facts.

    The skills and the spectrometer are seeded with the world's seed; the default segmenter is
    perception's :func:`~toolsmith.perception.segmentation.segment_scene`. When the scenario has
    ``faults``, the spectrometer lies about the objects they name.

    Raises:
        ScenarioError: The scenario has no PDDL problem to start from.
        PlannerError: Its PDDL does not parse or ground.
    """
    from toolsmith.perception.segmentation import declared_objects, segment_scene

    faults = world.scenario.faults
    spectrometer: SpectrumSensor = Spectrometer(seed=world.seed)
    if faults:
        spectrometer = LyingSpectrometer(spectrometer, faults)
    ctx = SkillContext.from_world(
        world, spectrometer=spectrometer, config=SkillConfig(seed=world.seed)
    )
    robot = SimRobot(world, ctx, told_yaws(world.scenario, settings.prior_jitter_m, world.seed))
    grounded = ground_scenario(world.scenario)
    facts = WorldFacts(
        grounded.task, grounded.binding, robot.held_pair, robot.prop_check, robot.use_actions()
    )
    return Services(
        settings=settings,
        grounded=grounded,
        declared=told_positions(
            declared_objects(world.scenario), settings.prior_jitter_m, world.seed
        ),
        robot=robot,
        segmenter=segmenter or segment_scene,
        components=components,
        world_facts=facts,
        operator=operator,
        trace=trace,
        clock=clock,
        magnets=robot.magnets(),
        jaws=robot.jaws(),
        viewpoint=np.asarray(world.camera.T_world_camera[:3, 3], dtype=np.float64),
        props=told_props(world.scenario),
        told_props=tuple(told_params(prop) for prop in world.props),
    )
