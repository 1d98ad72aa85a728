"""Putting scenario objects on the table: spawning, resting on the top, jitter, clearance checks."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np
import pybullet as p

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.layout import TABLE_TOP_Z_M
from toolsmith.worlds.pose import Pose

if TYPE_CHECKING:
    from toolsmith.worlds.catalogue import Catalogue
    from toolsmith.worlds.props.base import Prop
    from toolsmith.worlds.scenario import Scenario

REST_GAP_M = 0.001
"""Height of an object's lowest point above the table top when it is spawned to rest there (m)."""

MIN_CLEARANCE_M = 0.005
"""Closest two spawned objects (or an object and a prop or the robot) may be (m)."""


class ObjectSpawner(Protocol):
    """Makes the PyBullet body of a named object at a pose and returns its id."""

    def __call__(self, client_id: int, name: str, pose: Pose) -> int:
        """Spawn object ``name`` at ``pose`` in client ``client_id``; return the body id."""
        ...


def catalogue_spawner(folder: Path | None = None) -> ObjectSpawner:
    """Return a spawner that builds catalogue objects with ``worlds.bodies.spawn_object``.

    Args:
        folder: The catalogue folder; default the built-in ``worlds/data/objects``.
            It is loaded on the first spawn.
    """
    loaded: list[Catalogue] = []

    def spawn(client_id: int, name: str, pose: Pose) -> int:
        from toolsmith.worlds.bodies import spawn_object
        from toolsmith.worlds.catalogue import load_catalogue

        if not loaded:
            loaded.append(load_catalogue(folder))
        return int(spawn_object(client_id, loaded[0].spec(name), pose))

    return spawn


def jittered(pose: Pose, rng: np.random.Generator, jitter_m: float) -> Pose:
    """Return ``pose`` moved by a uniform draw in [-jitter_m, jitter_m] along x and y.

    The generator is drawn from even when ``jitter_m`` is 0, so draws stay aligned.
    """
    dx, dy = rng.uniform(-1.0, 1.0, size=2) * jitter_m
    x, y, z = pose.position
    return Pose((x + dx, y + dy, z), pose.quaternion)


def body_aabb(client_id: int, body: int) -> tuple[np.ndarray, np.ndarray]:
    """Return the world AABB (min, max corners, m) of a body over its base and every link."""
    lows, highs = [], []
    for link in range(-1, p.getNumJoints(body, physicsClientId=client_id)):
        low, high = p.getAABB(body, link, physicsClientId=client_id)
        lows.append(low)
        highs.append(high)
    return np.min(lows, axis=0), np.max(highs, axis=0)


def rest_on_table(client_id: int, body: int) -> None:
    """Move a body vertically so that its lowest point is :data:`REST_GAP_M` above the table."""
    low, _ = body_aabb(client_id, body)
    position, orientation = p.getBasePositionAndOrientation(body, physicsClientId=client_id)
    lifted = (position[0], position[1], position[2] + TABLE_TOP_Z_M + REST_GAP_M - float(low[2]))
    p.resetBasePositionAndOrientation(body, lifted, orientation, physicsClientId=client_id)


def check_clearance(
    client_id: int,
    scenario: Scenario,
    bodies: Mapping[str, int],
    others: Mapping[int, str],
) -> None:
    """Check that each object is at least :data:`MIN_CLEARANCE_M` from every other body.

    Args:
        client_id: The physics client, after spawning.
        scenario: The scenario, for the file and field names in messages.
        bodies: Object name -> body id, in scenario order.
        others: Body id -> description (a prop, the robot) of the other bodies to keep clear of.

    Raises:
        ScenarioError: ``<file>: objects[i] (<name>): overlaps objects[j] (<name>)``, or is
            closer than the clearance to it.
    """
    where = scenario.origin
    names = list(bodies)
    labels = {bodies[n]: f"objects[{i}] ({n})" for i, n in enumerate(names)}
    labels.update(others)
    p.performCollisionDetection(physicsClientId=client_id)
    for i, name in enumerate(names):
        body = bodies[name]
        later = [bodies[n] for n in names[i + 1 :]] + list(others)
        for other in later:
            gap = _gap_m(client_id, body, other)
            if gap is not None:
                verb = "overlaps" if gap < 0 else f"is {gap * 1000:.1f} mm from"
                raise ScenarioError(
                    f"{where}: objects[{i}] ({name}): {verb} {labels[other]} "
                    f"(at least {MIN_CLEARANCE_M * 1000:g} mm needed)"
                )


def check_above_table(
    client_id: int, scenario: Scenario, bodies: Mapping[str, int], table_id: int
) -> None:
    """Check that no object spawned at an explicit height starts inside the table.

    Raises:
        ScenarioError: ``<file>: objects[i].z: <name> starts inside the table``.
    """
    where = scenario.origin
    for i, placed in enumerate(scenario.objects):
        if placed.on_table:
            continue
        points = p.getClosestPoints(bodies[placed.name], table_id, 0.0, physicsClientId=client_id)
        if any(point[8] < -1e-4 for point in points):
            raise ScenarioError(
                f"{where}: objects[{i}].z: {placed.name} starts inside the table "
                f"(its top is at z = {TABLE_TOP_Z_M} m)"
            )


def _gap_m(client_id: int, body: int, other: int) -> float | None:
    """Return the smallest signed distance between two bodies if below the clearance."""
    points = p.getClosestPoints(body, other, MIN_CLEARANCE_M, physicsClientId=client_id)
    if not points:
        return None
    return float(min(point[8] for point in points))


def prop_labels(props: Sequence[Prop], scenario: Scenario) -> dict[int, str]:
    """Return body id -> ``props[i] (<kind>)`` for every body of the props."""
    labels = {}
    for i, (prop, spec) in enumerate(zip(props, scenario.props, strict=True)):
        for body in prop.body_ids:
            labels[int(body)] = f"props[{i}] ({spec.kind})"
    return labels
