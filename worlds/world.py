"""The PyBullet tabletop world of a scenario: floor, table, Panda, camera, objects and props.

``World.create(scenario)`` connects a fresh physics client (DIRECT unless ``gui``), sets gravity,
a 1/240 s step and deterministic contact ordering, and builds the fixed layout of
:mod:`worlds.layout`: a plane, a static table (top at z = 0.6 m, 0.8 m x 1.2 m), the Panda on
a pedestal at (0, 0, 0.6) facing +x in its home pose (held by position motors), and the RGB-D
camera at (1.15, 0, 1.3) looking at (0.5, 0, 0.6) on the table. It then spawns the scenario's
props and objects, checks that no object is within 5 mm of another body (the table aside) and
lets them settle.

Determinism: a world is a function of the scenario, the seed and the calls made on it. The seed
drives the camera's depth noise, the props' random placements and, when
``WorldConfig.pose_jitter_m`` is above 0, a uniform jitter of every object's x and y; with the
default zero jitter the physics trajectory does not depend on the seed at all.
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType, TracebackType

import numpy as np
import pybullet as p

from toolsmith.worlds import layout
from toolsmith.worlds.camera import CameraIntrinsics, RGBDCamera
from toolsmith.worlds.depth_noise import DepthNoise
from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.placement import (
    ObjectSpawner,
    catalogue_spawner,
    check_above_table,
    check_clearance,
    jittered,
    prop_labels,
    rest_on_table,
)
from toolsmith.worlds.pose import Pose
from toolsmith.worlds.props import Prop, spawn_props
from toolsmith.worlds.scenario import PropSpec, Scenario, load_scenario

TIME_STEP_S = 1.0 / 240.0
"""Physics step (s), PyBullet's default and the rate the arm is controlled at."""

GRAVITY_M_S2 = 9.81


@dataclass(frozen=True)
class WorldConfig:
    """Options of a world beyond its scenario.

    Attributes:
        pose_jitter_m: Half-width of a uniform, seeded jitter of each object's x and y (m);
            0 places objects exactly where the scenario says.
        settle_s: Simulated time to let the objects come to rest after building (s).
        intrinsics: The fixed camera's intrinsics.
        depth_noise: The fixed camera's depth noise model.
    """

    pose_jitter_m: float = 0.0
    settle_s: float = 0.5
    intrinsics: CameraIntrinsics = field(default_factory=CameraIntrinsics)
    depth_noise: DepthNoise = field(default_factory=DepthNoise)

    def __post_init__(self) -> None:
        """Reject negative jitter or settling time."""
        if not 0.0 <= self.pose_jitter_m <= 0.05:
            raise ValueError(
                f"WorldConfig: pose_jitter_m: expected 0 to 0.05 m, got {self.pose_jitter_m}"
            )
        if self.settle_s < 0.0:
            raise ValueError(f"WorldConfig: settle_s: expected >= 0, got {self.settle_s}")


class World:
    """A built tabletop world; make one with :meth:`World.create` and close it after use.

    Attributes:
        client_id: The PyBullet physics client; pass it to every PyBullet call.
        scenario: The scenario it was built from.
        seed: The seed it was built with.
        robot_id: The Panda body.
        table_id: The table body (static).
        plane_id: The floor body (static).
        bodies: Scenario object name -> body id, in scenario order.
        props: The task props, in scenario order.
        camera: The fixed RGB-D camera.
    """

    def __init__(
        self,
        client_id: int,
        scenario: Scenario,
        seed: int,
        static_ids: tuple[int, int, int],
        bodies: Mapping[str, int],
        props: tuple[Prop, ...],
        camera: RGBDCamera,
    ) -> None:
        self.client_id = client_id
        self.scenario = scenario
        self.seed = seed
        self.plane_id, self.table_id, self.robot_id = static_ids
        self.bodies: Mapping[str, int] = MappingProxyType(dict(bodies))
        self.props = props
        self.camera = camera
        self._steps = 0
        self._connected = True

    @classmethod
    def create(
        cls,
        scenario: Scenario | str | Path,
        gui: bool = False,
        seed: int | None = None,
        config: WorldConfig | None = None,
        spawner: ObjectSpawner | None = None,
    ) -> World:
        """Build the world of a scenario in a new physics client.

        Args:
            scenario: A scenario, or a built-in scenario's name or a scenario file.
            gui: Open PyBullet's GUI instead of a headless DIRECT client.
            seed: Seed of the camera noise, props and jitter; default the scenario's seed.
            config: Jitter, settling time and camera options; default :class:`WorldConfig`.
            spawner: Makes an object's body from its name; default the catalogue's
                ``worlds.bodies.spawn_object``.

        Returns:
            The world, settled for ``config.settle_s``.

        Raises:
            ScenarioError: A bad scenario, an unknown object or overlapping placements (the
                client is closed again).
        """
        if not isinstance(scenario, Scenario):
            scenario = load_scenario(scenario)
        config = config or WorldConfig()
        seed = scenario.seed if seed is None else seed
        client_id = _connect(gui)
        # The GUI would redraw after every body added: building takes 20 s instead of 1.
        _rendering(client_id, gui, enabled=False)
        try:
            static_ids = layout.build_fixed_scene(client_id)
            props = _spawn_props(client_id, scenario, seed)
            bodies = _spawn_objects(
                client_id, scenario, spawner or catalogue_spawner(), seed, config.pose_jitter_m
            )
            others = {**prop_labels(props, scenario), static_ids[2]: "the robot"}
            check_clearance(client_id, scenario, bodies, others)
            check_above_table(client_id, scenario, bodies, static_ids[1])
        except BaseException:
            p.disconnect(physicsClientId=client_id)
            raise
        _rendering(client_id, gui, enabled=True)
        camera = RGBDCamera.looking_at(
            client_id,
            layout.CAMERA_EYE_M,
            layout.CAMERA_TARGET_M,
            config.intrinsics,
            config.depth_noise,
            seed,
        )
        world = cls(client_id, scenario, seed, static_ids, bodies, props, camera)
        world.settle(config.settle_s)
        return world

    @property
    def sim_time_s(self) -> float:
        """Simulated time since the world was built (s), counting the steps made by :meth:`step`."""
        return self._steps * TIME_STEP_S

    @property
    def closed(self) -> bool:
        """Whether the physics client has been disconnected."""
        return not self._connected

    def step(self, n: int = 1) -> None:
        """Advance the physics by ``n`` steps of :data:`TIME_STEP_S`."""
        for _ in range(n):
            p.stepSimulation(physicsClientId=self.client_id)
        self._steps += n

    def settle(self, seconds: float = 1.0, speed_tol_m_s: float = 0.002) -> float:
        """Step until every body other than the robot is at rest, for at most ``seconds``.

        Args:
            seconds: The longest simulated time to wait (s).
            speed_tol_m_s: A body is at rest when its linear speed is below this and its angular
                speed below 10 times this in rad/s.

        Returns:
            The simulated time spent (s), a multiple of 0.05 s.
        """
        chunk = 12
        spent = 0
        movable = [b for b in _body_ids(self.client_id) if b != self.robot_id]
        while spent * TIME_STEP_S < seconds - 1e-9:
            self.step(chunk)
            spent += chunk
            if all(_at_rest(self.client_id, b, speed_tol_m_s) for b in movable):
                break
        return spent * TIME_STEP_S

    def state_hash(self, decimals: int = 6) -> str:
        """Return a SHA-256 hex digest of every body's base pose and joint positions.

        Values are rounded to ``decimals`` places, so two worlds that went through the same
        physics give the same digest.
        """
        digest = hashlib.sha256()
        for body in _body_ids(self.client_id):
            position, orientation = p.getBasePositionAndOrientation(
                body, physicsClientId=self.client_id
            )
            joints = [
                p.getJointState(body, j, physicsClientId=self.client_id)[0]
                for j in range(p.getNumJoints(body, physicsClientId=self.client_id))
            ]
            # Adding 0.0 turns -0.0 into 0.0, so the sign of a rounded zero cannot differ.
            values = [round(float(v), decimals) + 0.0 for v in (*position, *orientation, *joints)]
            digest.update(f"{body}:{values}\n".encode())
        return digest.hexdigest()

    def close(self) -> None:
        """Disconnect the physics client; closing twice does nothing."""
        if self._connected:
            p.disconnect(physicsClientId=self.client_id)
            self._connected = False

    def __enter__(self) -> World:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()


def _connect(gui: bool) -> int:
    """Connect a physics client and set gravity, the time step and deterministic contacts.

    Raises:
        ScenarioError: for a GUI without a display (PyBullet would end the process).
    """
    if gui and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ScenarioError(
            "--gui: no display (DISPLAY is not set); run without --gui, or under xvfb-run"
        )
    client_id = p.connect(p.GUI if gui else p.DIRECT)
    if client_id < 0:
        raise RuntimeError("PyBullet: cannot connect a physics client")
    p.setGravity(0.0, 0.0, -GRAVITY_M_S2, physicsClientId=client_id)
    p.setTimeStep(TIME_STEP_S, physicsClientId=client_id)
    p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=client_id)
    if gui:
        p.configureDebugVisualizer(p.COV_ENABLE_GUI, 0, physicsClientId=client_id)
        p.resetDebugVisualizerCamera(
            1.6, 50.0, -35.0, layout.OVERVIEW_TARGET_M, physicsClientId=client_id
        )
    return client_id


def _rendering(client_id: int, gui: bool, enabled: bool) -> None:
    """Switch the GUI's drawing on or off (nothing to do in DIRECT mode)."""
    if gui:
        p.configureDebugVisualizer(p.COV_ENABLE_RENDERING, int(enabled), physicsClientId=client_id)


def _spawn_objects(
    client_id: int, scenario: Scenario, spawner: ObjectSpawner, seed: int, jitter_m: float
) -> dict[str, int]:
    """Spawn the scenario's objects, jittered and lowered onto the table where asked."""
    rng = np.random.default_rng([seed, 1])
    where = scenario.origin
    bodies = {}
    for i, placed in enumerate(scenario.objects):
        try:
            body = spawner(client_id, placed.name, jittered(placed.pose, rng, jitter_m))
        except ScenarioError as exc:
            raise ScenarioError(f"{where}: objects[{i}].name: {exc}") from exc
        if placed.on_table:
            rest_on_table(client_id, body)
        bodies[placed.name] = body
    return bodies


@contextmanager
def table_with_props(
    props: Sequence[PropSpec], seed: int, where: str
) -> Iterator[tuple[int, tuple[int, int, int], tuple[Prop, ...]]]:
    """A DIRECT client with the fixed scene and the props only (no objects).

    Args:
        props: The props.
        seed: The props' seed (their random placements).
        where: How messages name the props' source.

    Yields:
        The client id, the plane, table and robot ids, and the props.

    Raises:
        ScenarioError: A prop that does not build or that overlaps another prop or the robot.
    """
    client_id = _connect(False)
    try:
        static_ids = layout.build_fixed_scene(client_id)
        built = _build_props(client_id, props, seed, where)
        p.performCollisionDetection(physicsClientId=client_id)
        solids = [(i, b) for i, prop in enumerate(built) for b in prop.body_ids]
        for i, body in solids:
            others = [b for j, b in solids if j > i] + [static_ids[2]]
            if any(p.getClosestPoints(body, o, 0.0, physicsClientId=client_id) for o in others):
                raise ScenarioError(f"{where}: props[{i}] overlaps another body")
        yield client_id, static_ids, built
    finally:
        p.disconnect(physicsClientId=client_id)


def _spawn_props(client_id: int, scenario: Scenario, seed: int) -> tuple[Prop, ...]:
    """Build the scenario's props with :func:`worlds.props.spawn_props`."""
    return _build_props(client_id, scenario.props, seed, scenario.origin)


def _build_props(
    client_id: int, props: Sequence[PropSpec], seed: int, where: str
) -> tuple[Prop, ...]:
    """Build props with :func:`worlds.props.spawn_props`."""
    if not props:
        return ()
    specs = [{"kind": spec.kind, "pose": _upright_pose(spec.pose), **spec.parameters}
             for spec in props]  # fmt: skip
    return tuple(spawn_props(client_id, specs, seed, source=f"{where}: props"))


def _upright_pose(pose: Pose) -> dict[str, object]:
    """Return a pose as ``worlds.props`` reads it: position and the yaw about z (rad)."""
    qx, qy, qz, qw = pose.quaternion
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return {"position": list(pose.position), "yaw": yaw}


def _body_ids(client_id: int) -> list[int]:
    """Return every body id in the client, in creation order."""
    count = p.getNumBodies(physicsClientId=client_id)
    return [p.getBodyUniqueId(i, physicsClientId=client_id) for i in range(count)]


def _at_rest(client_id: int, body: int, speed_tol_m_s: float) -> bool:
    """Return whether a body's base moves slower than the tolerance."""
    linear, angular = p.getBaseVelocity(body, physicsClientId=client_id)
    return bool(
        np.linalg.norm(linear) < speed_tol_m_s and np.linalg.norm(angular) < 10 * speed_tol_m_s
    )
