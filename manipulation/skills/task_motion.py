"""What a task motion is given: the skill it runs in, and the poses the six motions share.

A task motion (:data:`TaskMotion`) is a generator over a :class:`MotionSkill`, the held tool
and the task's prop; the motions are in :mod:`.woodworking`, :mod:`.cooking` and
:mod:`.cleaning`, and :mod:`.motions` names them for :class:`~.use.UseSkill`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator

import numpy as np
from numpy.typing import NDArray

from toolsmith.manipulation.skills.base import SkillBase, SkillFailed
from toolsmith.manipulation.skills.geometry import DOWN, Vector, axis_angle, rotation_between
from toolsmith.manipulation.skills.shape import PartShape, part_shape
from toolsmith.manipulation.skills.tool import HeldTool
from toolsmith.manipulation.skills.transport import COMFORT_RADIUS_M
from toolsmith.worlds.props.base import Prop


class MotionSkill(SkillBase):
    """A skill that moves a joined tool: what every task motion may call on it."""

    def shape(self, tool: HeldTool) -> PartShape:
        """The action part measured in the hand frame now.

        Raises (inside the body):
            SkillFailed: when the tool holds no action part.
        """
        if tool.join is None:
            raise SkillFailed(f"{tool.handle_name} holds no action part")
        return part_shape(tool, self.ctx.spec(tool.join.part_name))


TaskMotion = Callable[[MotionSkill, HeldTool, Prop], Generator[None, None, None]]
"""A task's tool motion: run on the skill, with the held tool, against the task's prop."""


def hanging(frame: NDArray[np.float64], shape: PartShape) -> NDArray[np.float64]:
    """The ``M`` rotation (3, 3) that turns the tool so the action part hangs below the grip.

    The smallest turn that points the grip-to-part direction straight down.
    """
    return rotation_between(frame @ shape.centre, DOWN) @ frame


def yawed(rotation: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    """``rotation`` turned by ``angle`` (rad) about world z."""
    return axis_angle((0.0, 0.0, 1.0), angle) @ rotation


def across(
    shape: PartShape, rotation: NDArray[np.float64], direction: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``rotation`` yawed so the part's widest horizontal axis lies across ``direction``."""
    wide = shape.width_axis(rotation)
    current = float(np.arctan2(wide[1], wide[0]))
    wanted = float(np.arctan2(direction[1], direction[0])) + np.pi / 2.0
    turn = float(np.remainder(wanted - current + np.pi / 2.0, np.pi) - np.pi / 2.0)
    return yawed(rotation, turn)


COMFORT_BAND_M = 0.15
"""How far from the comfortable radius the hand may work before a tool is turned, m."""

LEANS_RAD: tuple[float, ...] = (0.0, math.radians(25.0), math.radians(45.0))
"""Tilts tried, in order, when a hanging tool puts the hand out of reach (a long tool)."""


def leaned(
    rotation: NDArray[np.float64], toward: NDArray[np.float64], angle: float
) -> NDArray[np.float64]:
    """Return ``rotation`` tilted by ``angle`` (rad) so the tool leans toward ``toward``.

    The part of the tool above its head leans toward the horizontal direction ``toward``.
    """
    return axis_angle(np.cross([0.0, 0.0, 1.0], toward), angle) @ rotation


def comfortable_heading(
    target: Vector, reach_m: float, current: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Return a horizontal heading (unit) that keeps the hand in comfortable reach.

    The tool's working point reaches ``reach_m`` ahead of the hand and sits on ``target``;
    headings go in 30 degree steps, the hand should stay within :data:`COMFORT_BAND_M` of
    :data:`COMFORT_RADIUS_M` from the robot base, and within that band the heading nearest
    ``current`` wins.
    """
    now = math.atan2(float(current[1]), float(current[0]))
    options = []
    for k in range(12):
        angle = now + k * math.pi / 6
        heading = np.array([math.cos(angle), math.sin(angle), 0.0])
        hand = np.asarray(target, dtype=np.float64) - heading * reach_m
        turn = abs(math.remainder(angle - now, 2 * math.pi))
        outside = max(0.0, abs(math.hypot(hand[0], hand[1]) - COMFORT_RADIUS_M) - COMFORT_BAND_M)
        options.append((outside + 0.01 * turn, k, heading))
    return np.asarray(min(options, key=lambda o: (o[0], o[1]))[2], dtype=np.float64)
