"""What every skill acts on: the arm and its executor, the named bodies, their specs, the props.

A :class:`SkillContext` is built once per world (``SkillContext.from_world``) and shared by the
skills run in it; it also remembers the tool in the hand between a join and a use.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from toolsmith.manipulation.arm import PandaArm
from toolsmith.manipulation.errors import ManipulationError
from toolsmith.manipulation.execution import TrajectoryExecutor
from toolsmith.manipulation.grasping import GraspConfig, Grasper
from toolsmith.manipulation.motion_generator import MotionGenerator
from toolsmith.manipulation.skills.estimate import ObjectEstimate
from toolsmith.manipulation.skills.geometry import Frame, body_pose
from toolsmith.manipulation.skills.prop_estimate import PropEstimate
from toolsmith.manipulation.skills.results import SkillFailed
from toolsmith.worlds.object_spec import ObjectSpec
from toolsmith.worlds.props.base import Prop
from toolsmith.worlds.props.screw import ScrewProp
from toolsmith.worlds.spectrometer import SpectrumSensor

if TYPE_CHECKING:
    from toolsmith.manipulation.skills.tool import HeldTool
    from toolsmith.worlds.world import World

TIME_STEP_S = 1.0 / 240.0
"""The physics step the skills assume (the world's)."""


@dataclass(frozen=True)
class SkillConfig:
    """Settings shared by the skills.

    Attributes:
        hand_force_n: largest force (N, and torque in N m) of the constraint that holds the
            handle in the hand. 10 N carries, presses and swings these light tools (under
            0.5 kg) and stays below the nail's 30 N resistance, so a blow drives the nail only
            by the momentum of the tool, never by the arm pushing through a foam head.
        safe_height_m: least height above the table top of the hand while it carries or
            turns a tool above the objects (m); the crossing is collision-checked with the
            tool attached, so this only keeps it from skimming the table.
        speed: share of the Panda's joint velocity and acceleration limits used for free
            motions (contact motions use their own, lower, shares).
        wrist_velocity_rad_s: velocity limit of the virtual wrist (see ``tool``).
        wrist_acceleration_rad_s2: acceleration limit of the virtual wrist.
        grip_force_n: closing force of each finger on the handle, N.
        seed: seed of IK restarts and sampling planners.
        sleeping: let bodies at rest sleep (PyBullet's deactivation): objects lying on the
            table then cost nothing per step, which makes the simulation 5-10 times faster.
            A sleeping body wakes when something awake touches it; held tool bodies never
            sleep.
    """

    hand_force_n: float = 10.0
    safe_height_m: float = 0.22
    speed: float = 0.8
    wrist_velocity_rad_s: float = 3.0
    wrist_acceleration_rad_s2: float = 12.0
    grip_force_n: float = 20.0
    seed: int = 0
    sleeping: bool = True

    def __post_init__(self) -> None:
        """Check that every setting is positive and the speed share at most 1."""
        for name in self.__dataclass_fields__:
            if name not in ("seed", "sleeping") and not getattr(self, name) > 0.0:
                raise ValueError(f"SkillConfig.{name} must be > 0, got {getattr(self, name)}")
        if self.speed > 1.0:
            raise ValueError(f"SkillConfig.speed must be <= 1, got {self.speed}")


@dataclass
class SkillContext:
    """The world as the skills see it.

    Attributes:
        client_id: PyBullet physics client.
        arm: the Panda.
        executor: tracks the arm's trajectories (shared by every skill).
        motion: plans collision-free arm motions among ``obstacles``.
        grasper: the gripper primitives (finger-force checks).
        table_id: the table body.
        bodies: object name -> body id.
        specs: object name -> catalogue spec (true material, magnets, tool roles).
        props: the task props.
        spectrometer: the sensor ``scan`` reads, or None.
        config: shared settings.
        obstacles: static bodies and objects the arm must avoid in free motion.
        held: the tool in the hand, if any (set by ``join``).
        estimates: object name -> where perception last saw it (set by the executive before
            each skill); the skills aim their first contact with an object at its estimate.
        aim_at_truth: whether an object without an estimate is aimed at by the simulator's
            truth (suite verification, ``try`` and the skill tests: what a construction can do
            when the robot knows where everything lies); when False (the executive's runs), a
            skill acting on such an object fails with "X is not perceived" (:mod:`~.estimate`).
        unseen: object name -> why the executive gave it no estimate (not in the latest frame,
            a fit too poor to act on); the reason a skill acting on it fails with.
        prop_estimates: prop kind -> its moving part as perceived (set by the executive before
            each skill); the use skills aim at it (:meth:`prop_target`, :meth:`slot_yaw`).
        props_unseen: prop kind -> why the executive gave it no estimate (the camera did not
            read it); the reason a skill acting on it fails with.
    """

    client_id: int
    arm: PandaArm
    executor: TrajectoryExecutor
    motion: MotionGenerator
    grasper: Grasper
    table_id: int
    bodies: Mapping[str, int]
    specs: Mapping[str, ObjectSpec]
    props: tuple[Prop, ...]
    spectrometer: SpectrumSensor | None
    config: SkillConfig
    obstacles: tuple[int, ...] = ()
    held: HeldTool | None = field(default=None)
    estimates: dict[str, ObjectEstimate] = field(default_factory=dict)
    aim_at_truth: bool = True
    unseen: dict[str, str] = field(default_factory=dict)
    prop_estimates: dict[str, PropEstimate] = field(default_factory=dict)
    props_unseen: dict[str, str] = field(default_factory=dict)

    @classmethod
    def from_world(
        cls,
        world: World,
        specs: Mapping[str, ObjectSpec] | None = None,
        spectrometer: SpectrumSensor | None = None,
        config: SkillConfig | None = None,
    ) -> SkillContext:
        """Build the context of a :class:`worlds.world.World`.

        Args:
            world: the built world.
            specs: object specs by name; default the built-in catalogue's.
            spectrometer: the sensor for ``scan``; default none.
            config: shared settings.

        Raises:
            ManipulationError: when an object of the world has no spec.
        """
        specs = _specs_of(world, specs)
        cfg = config or SkillConfig()
        cid = world.client_id
        arm = PandaArm(cid, world.robot_id)
        executor = TrajectoryExecutor(cid, arm, TIME_STEP_S)
        obstacles = _obstacles(cid, world.table_id, world.bodies.values(), world.props)
        motion = MotionGenerator(cid, arm, obstacles, seed=cfg.seed, dt=TIME_STEP_S)
        grasper = Grasper(arm, executor, motion, GraspConfig(grip_force_n=cfg.grip_force_n))
        if cfg.sleeping:
            allow_sleeping(cid, world.robot_id)
        return cls(
            client_id=cid,
            arm=arm,
            executor=executor,
            motion=motion,
            grasper=grasper,
            table_id=world.table_id,
            bodies=MappingProxyType(dict(world.bodies)),
            specs=specs,
            props=tuple(world.props),
            spectrometer=spectrometer,
            config=cfg,
            obstacles=obstacles,
        )

    def body(self, name: str) -> int:
        """Return the body id of object ``name``.

        Raises:
            ManipulationError: for an unknown name (the known ones are listed).
        """
        if name not in self.bodies:
            raise ManipulationError(f"unknown object {name!r} (known: {', '.join(self.bodies)})")
        return self.bodies[name]

    def frame_of(self, name: str) -> Frame:
        """Return where object ``name`` lies: its estimate's frame, else the simulator's truth.

        Raises:
            ManipulationError: for an unknown name.
            SkillFailed: No estimate where the truth may not be aimed at (:meth:`_estimate`).
        """
        body = self.body(name)
        estimate = self._estimate(name)
        return estimate.frame if estimate is not None else body_pose(self.client_id, body)

    def _estimate(self, name: str) -> ObjectEstimate | None:
        """Return ``name``'s estimate, or None where the truth may be aimed at instead.

        Raises (inside a skill body):
            SkillFailed: No estimate, and the truth may not be aimed at (or the executive said
                why it gave none): "<name> is not perceived (<why>)".
        """
        estimate = self.estimates.get(name)
        if estimate is None and (name in self.unseen or not self.aim_at_truth):
            why = self.unseen.get(name, "no estimate")
            raise SkillFailed(f"{name} is not perceived ({why})")
        return estimate

    def prop_target(self, prop: Prop) -> NDArray[np.float64]:
        """Return where a tool should act on ``prop``'s moving part, (3,) world frame, m.

        The estimate when the context holds one, else the simulator's ``target_position``
        (only where the truth may be aimed at).

        Raises:
            SkillFailed: No estimate where the truth may not be aimed at (:meth:`_prop_estimate`).
        """
        estimate = self._prop_estimate(prop)
        if estimate is not None:
            return np.array(estimate.target_m, dtype=np.float64)
        return np.asarray(prop.target_position())

    def prop_carried(self, prop: Prop, predicted: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return where ``prop``'s moving part is once a skill has carried it (the egg lifted).

        ``predicted`` (3,) world m, where the skill's own motion put it, when the skills aim
        at estimates (the camera read the part before it was moved); the simulator's
        ``target_position`` where the truth is aimed at (no estimate and ``aim_at_truth``).

        Raises:
            SkillFailed: No estimate where the truth may not be aimed at.
        """
        if self._prop_estimate(prop) is not None:
            return np.array(predicted, dtype=np.float64)
        return np.asarray(prop.target_position())

    def slot_yaw(self, prop: ScrewProp) -> float:
        """Return the screw slot's direction, yaw about world z (rad), like :meth:`prop_target`.

        Raises:
            SkillFailed: No estimate where the truth may not be aimed at.
        """
        estimate = self._prop_estimate(prop)
        if estimate is not None:
            assert estimate.slot_yaw_rad is not None
            return estimate.slot_yaw_rad
        return prop.slot_yaw()

    def _prop_estimate(self, prop: Prop) -> PropEstimate | None:
        """Return ``prop``'s estimate, or None where the truth may be aimed at instead.

        Raises (inside a skill body):
            SkillFailed: No estimate, and the truth may not be aimed at (or the executive said
                why it gave none): "the <kind> is not perceived (<why>)".
        """
        estimate = self.prop_estimates.get(prop.kind)
        if estimate is None and (prop.kind in self.props_unseen or not self.aim_at_truth):
            why = self.props_unseen.get(prop.kind, "no estimate")
            raise SkillFailed(f"the {prop.kind} is not perceived ({why})")
        return estimate

    def top_z_of(self, name: str) -> float:
        """Return the height of object ``name``'s top (the highest seen point, else the truth's)."""
        body = self.body(name)
        estimate = self._estimate(name)
        if estimate is not None:
            return estimate.top_z_m
        return float(p.getAABB(body, -1, physicsClientId=self.client_id)[1][2])

    def low_z_of(self, name: str) -> float:
        """Return the height of object ``name``'s lowest point (its model at :meth:`frame_of`)."""
        position, rotation = self.frame_of(name)
        low, high = self.spec(name).aabb_local
        corners = np.array([[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1])
                            for z in (low[2], high[2])])  # fmt: skip
        return float((corners @ rotation.T + position)[:, 2].min())

    def surface_above(self, name: str, point: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return object ``name``'s top surface straight above ``point`` (3,), world, m.

        From the estimate, the highest seen point near there; from the truth, a ray cast down
        onto the body. When neither finds the object there, ``point`` itself.
        """
        body = self.body(name)
        estimate = self._estimate(name)
        if estimate is not None:
            seen = estimate.surface_above(point)
            return point if seen is None else seen
        low, high = p.getAABB(body, -1, physicsClientId=self.client_id)
        start = [float(point[0]), float(point[1]), high[2] + 0.002]
        end = [float(point[0]), float(point[1]), low[2] - 0.01]
        hit, _, _, position, _ = p.rayTest(start, end, physicsClientId=self.client_id)[0]
        return np.asarray(position, dtype=np.float64) if hit == body else point

    def spec(self, name: str) -> ObjectSpec:
        """Return the catalogue spec of object ``name`` (raises like :meth:`body`)."""
        self.body(name)
        return self.specs[name]

    def name_of(self, body_id: int) -> str | None:
        """Return the object name of ``body_id``, or None when it is not a scenario object."""
        for name, body in self.bodies.items():
            if body == body_id:
                return name
        return None

    def describe(self, body_id: int) -> str:
        """Name a body for people: an object's name, the table, a prop's kind or the robot."""
        name = self.name_of(body_id)
        if name is not None:
            return name
        if body_id == self.table_id:
            return "the table"
        if body_id == self.arm.body_id:
            return "the robot"
        for prop in self.props:
            if body_id in prop.body_ids:
                return f"the {prop.kind} prop"
        return "the scene"

    def prop(self, kind: str) -> Prop:
        """Return the first prop of ``kind`` (e.g. ``"nail"``).

        Raises:
            ManipulationError: when the world has none (the present kinds are listed).
        """
        for prop in self.props:
            if prop.kind == kind:
                return prop
        present = ", ".join(prop.kind for prop in self.props) or "none"
        raise ManipulationError(f"the world has no {kind!r} prop (props: {present})")


def _specs_of(world: World, specs: Mapping[str, ObjectSpec] | None) -> Mapping[str, ObjectSpec]:
    """The specs of the world's objects (default from the built-in catalogue), read-only."""
    if specs is None:
        from toolsmith.worlds.catalogue import load_catalogue

        specs = load_catalogue()
    missing = [name for name in world.bodies if name not in specs]
    if missing:
        raise ManipulationError(f"no catalogue spec for objects {missing}")
    return MappingProxyType({name: specs[name] for name in world.bodies})


def allow_sleeping(
    client_id: int, robot_id: int, rest_speed_m_s: float = 0.005, rest_spin_rad_s: float = 0.2
) -> None:
    """Let every dynamic body but the robot sleep, and put those already at rest to sleep.

    A body is at rest below ``rest_speed_m_s`` and ``rest_spin_rad_s``: small flat bodies (the
    dirt on the pane) keep rocking at a few hundredths of a rad/s and would never fall asleep
    by themselves.
    """
    for index in range(p.getNumBodies(physicsClientId=client_id)):
        body = p.getBodyUniqueId(index, physicsClientId=client_id)
        if body == robot_id or p.getDynamicsInfo(body, -1, physicsClientId=client_id)[0] == 0.0:
            continue
        p.changeDynamics(
            body, -1, activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING, physicsClientId=client_id
        )
        linear, angular = p.getBaseVelocity(body, physicsClientId=client_id)
        if np.linalg.norm(linear) < rest_speed_m_s and np.linalg.norm(angular) < rest_spin_rad_s:
            p.changeDynamics(
                body, -1, activationState=p.ACTIVATION_STATE_SLEEP, physicsClientId=client_id
            )


def _obstacles(
    client_id: int, table_id: int, objects: Iterable[int], props: Sequence[Prop]
) -> tuple[int, ...]:
    """Return the table, every scenario object and every static prop body.

    Moving prop parts, such as spheres and dirt, are small and left out of free-motion planning.
    """
    static = [
        body
        for prop in props
        for body in prop.body_ids
        if p.getDynamicsInfo(body, -1, physicsClientId=client_id)[0] == 0.0
        and p.getCollisionShapeData(body, -1, physicsClientId=client_id)
    ]
    return (table_id, *(int(b) for b in objects), *static)
