from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pybullet as p
import pytest

from toolsmith.worlds.bodies import (
    inertia_diagonal,
    object_aabb,
    object_dimensions,
    resting_pose,
    spawn_object,
)
from toolsmith.worlds.catalogue import Catalogue, load_catalogue
from toolsmith.worlds.pose import Pose

STEPS_2_S = 480  # PyBullet's default 240 Hz


@pytest.fixture(scope="module")
def catalogue() -> Catalogue:
    return load_catalogue()


@pytest.fixture()
def client() -> Iterator[int]:
    client_id = p.connect(p.DIRECT)
    try:
        p.setGravity(0.0, 0.0, -9.81, physicsClientId=client_id)
        plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=client_id)
        p.createMultiBody(0.0, plane, physicsClientId=client_id)
        yield client_id
    finally:
        p.disconnect(client_id)


def step(client_id: int, steps: int = STEPS_2_S) -> None:
    for _ in range(steps):
        p.stepSimulation(physicsClientId=client_id)


def test_every_object_falls_onto_the_plane_and_rests(client: int, catalogue: Catalogue) -> None:
    starts: dict[str, tuple[int, Pose]] = {}
    for i, (name, spec) in enumerate(catalogue.items()):
        pose = resting_pose(spec, 0.4 * (i % 9), 0.4 * (i // 9), 0.01, yaw=0.3 * i)
        starts[name] = (spawn_object(client, spec, pose), pose)
    step(client)
    for name, (body, start) in starts.items():
        position, quaternion = p.getBasePositionAndOrientation(body, physicsClientId=client)
        linear, angular = p.getBaseVelocity(body, physicsClientId=client)
        drift = np.hypot(position[0] - start.position[0], position[1] - start.position[1])
        assert drift < 0.03, name
        assert position[2] == pytest.approx(start.position[2] - 0.01, abs=0.005), name
        assert np.linalg.norm(linear) < 0.01 and np.linalg.norm(angular) < 0.1, name
        assert abs(np.dot(quaternion, start.quaternion)) > 0.999, name  # did not tip over


def test_body_carries_the_spec_constants(client: int, catalogue: Catalogue) -> None:
    spec = catalogue["steel_bowl"]
    body = spawn_object(client, spec, Pose((0.0, 0.0, 0.1)))
    info = p.getDynamicsInfo(body, -1, physicsClientId=client)
    assert info[0] == pytest.approx(spec.mass_kg)
    assert info[1] == pytest.approx(spec.friction)
    assert info[5] == pytest.approx(spec.restitution)
    assert np.allclose(info[2], inertia_diagonal(spec))
    assert np.allclose(info[3], 0.0)  # the inertial frame is the object frame
    square = catalogue["metal_square"]
    body = spawn_object(client, square, Pose((1.0, 0.0, 0.1)))
    mass = p.getDynamicsInfo(body, -1, physicsClientId=client)[0]
    assert mass == pytest.approx(0.08 * 0.08 * 0.003 * 7800.0)
    assert np.allclose(np.sort(object_dimensions(client, body)), [0.003, 0.08, 0.08], atol=0.003)
    low, high = object_aabb(client, body)
    assert np.allclose((low + high) / 2, [1.0, 0.0, 0.1], atol=1e-3)


def test_inertia_of_a_single_box_is_textbook(catalogue: Catalogue) -> None:
    spec = catalogue["purple_block"]
    side = 0.06
    assert np.allclose(inertia_diagonal(spec), spec.mass_kg * side**2 / 6.0)


def test_pose_round_trips_through_pybullet(client: int, catalogue: Catalogue) -> None:
    spec = catalogue["screwdriver_large"]
    pose = Pose.from_xyz_yaw(0.2, -0.1, 0.3, yaw=1.0)
    body = spawn_object(client, spec, pose)
    position, quaternion = p.getBasePositionAndOrientation(body, physicsClientId=client)
    assert np.allclose(position, pose.position) and np.allclose(quaternion, pose.quaternion)


def launch_sphere(client: int, velocity: tuple[float, float, float]) -> int:
    shape = p.createCollisionShape(p.GEOM_SPHERE, radius=0.012, physicsClientId=client)
    sphere = p.createMultiBody(0.01, shape, basePosition=[0.0, 0.0, 0.1], physicsClientId=client)
    p.resetBaseVelocity(sphere, list(velocity), physicsClientId=client)
    return int(sphere)


@pytest.mark.parametrize("name", ["steel_bowl", "red_bowl", "blue_cup"])
def test_vessel_holds_a_sphere_thrown_into_it(client: int, catalogue: Catalogue, name: str) -> None:
    spec = catalogue[name]
    spawn_object(client, spec, resting_pose(spec, 0.0, 0.0, 0.0))
    sphere = launch_sphere(client, (0.4, 0.1, 0.0))
    step(client)
    position, _ = p.getBasePositionAndOrientation(sphere, physicsClientId=client)
    assert np.hypot(position[0], position[1]) < spec.dimensions_m[0] / 2
    assert position[2] < spec.dimensions_m[2]


def test_flat_piece_does_not_hold_the_sphere(client: int, catalogue: Catalogue) -> None:
    spec = catalogue["metal_square"]
    spawn_object(client, spec, resting_pose(spec, 0.0, 0.0, 0.0))
    sphere = launch_sphere(client, (0.4, 0.1, 0.0))
    step(client)
    position, _ = p.getBasePositionAndOrientation(sphere, physicsClientId=client)
    assert np.hypot(position[0], position[1]) > 0.06
