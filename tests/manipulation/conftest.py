"""DIRECT-mode PyBullet fixture for the manipulation tests: a plane and a Panda."""

from __future__ import annotations

from collections.abc import Iterator

import pybullet as p
import pytest
from panda_scene import Scene, open_scene


@pytest.fixture
def scene() -> Iterator[Scene]:
    world = open_scene()
    yield world
    p.disconnect(world.client_id)
