"""Worlds for the skill tests: a built-in scenario, or its props with other objects on the table."""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from contextlib import contextmanager

from toolsmith.manipulation.skills import SkillContext
from toolsmith.worlds.pose import Pose
from toolsmith.worlds.scenario import PlacedObject, Scenario, load_scenario
from toolsmith.worlds.spectrometer import Spectrometer
from toolsmith.worlds.world import World


def custom_scenario(base: str, objects: Mapping[str, tuple[float, float, float]]) -> Scenario:
    """The built-in scenario ``base`` with only ``objects`` (name -> x, y, yaw in degrees)."""
    scenario = load_scenario(base)
    placed = tuple(
        PlacedObject(name, Pose.from_xyz_yaw(x, y, 0.6, math.radians(yaw)))
        for name, (x, y, yaw) in objects.items()
    )
    return Scenario(
        f"{scenario.name}-custom",
        scenario.domain,
        scenario.task,
        placed,
        scenario.props,
        scenario.seed,
    )


@contextmanager
def skill_world(
    scenario: str | Scenario, spectrometer: bool = False
) -> Iterator[tuple[World, SkillContext]]:
    """A DIRECT world and its skill context; the client is closed afterwards."""
    world = World.create(scenario)
    try:
        sensor = Spectrometer(seed=0) if spectrometer else None
        yield world, SkillContext.from_world(world, spectrometer=sensor)
    finally:
        world.close()
