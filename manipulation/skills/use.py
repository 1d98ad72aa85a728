"""``use(tool, task)``: run the tool motion of one of the six tasks and report the prop's check.

Every motion is a sequence of arm trajectories (keyframes timed with toppra, executed by the
``TrajectoryExecutor``), designed on points of the joined action part (:mod:`.shape`); the
outcome is the prop's physical check (``Prop.check`` reads joint positions and body poses),
also when the motion stops early (the tool came apart, a pose was out of reach): the reason
then says why, and the check decides.
The motions are in :mod:`.woodworking` (hit, screw), :mod:`.cooking` (flip, scoop) and
:mod:`.cleaning` (rake, squeegee).

Simplification: while a tool is used, its handle does not collide with the prop's bodies, only
the action part does. The motions are designed so the action part does the work; the filter
keeps the catalogue's rigid, always-open pliers and tongs jaws and long handles from snagging
on rims and walls that a real, closed tool would clear.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator, Mapping
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

from manipulation.errors import ManipulationError
from manipulation.skills.base import SkillBase, SkillFailed
from manipulation.skills.context import SkillContext
from manipulation.skills.geometry import DOWN, Vector, axis_angle, rotation_between
from manipulation.skills.results import SkillResult
from manipulation.skills.shape import PartShape, part_shape
from manipulation.skills.tool import HeldTool
from manipulation.skills.transport import COMFORT_RADIUS_M
from worlds.props.base import Prop

TaskMotion = Callable[["UseSkill", HeldTool, Prop], Generator[None, None, None]]

TASK_PROPS: Mapping[str, str] = MappingProxyType(
    {
        "hit": "nail",
        "screw": "screw",
        "flip": "pan",
        "scoop": "pot",
        "rake": "rake_zone",
        "squeegee": "pane",
    }
)
"""Task (a scenario's tool-use action) -> the kind of prop whose check judges it."""

SETTLE_S = 0.5
"""Time the world is left to come to rest before the prop is checked, s."""


def _tasks() -> dict[str, TaskMotion]:
    from manipulation.skills.cleaning import rake, squeegee
    from manipulation.skills.cooking import flip, scoop
    from manipulation.skills.woodworking import hit, screw

    return {
        "hit": hit,
        "screw": screw,
        "flip": flip,
        "scoop": scoop,
        "rake": rake,
        "squeegee": squeegee,
    }


class UseSkill(SkillBase):
    """Use the held, joined tool for ``task`` on the world's prop of that task."""

    name = "use"

    def __init__(self, ctx: SkillContext, tool: HeldTool | None, task: str) -> None:
        """Check the task and find its prop; nothing moves before ``step``.

        Args:
            ctx: the world.
            tool: the joined tool (default: the one in the hand).
            task: one of :data:`TASK_PROPS`.

        Raises:
            ManipulationError: on an unknown task (the valid ones are listed) or a world
                without the task's prop.
        """
        super().__init__(ctx)
        if task not in TASK_PROPS:
            raise ManipulationError(f"unknown task {task!r} (valid: {', '.join(TASK_PROPS)})")
        self.task = task
        self.tool = tool
        self.prop = ctx.prop(TASK_PROPS[task])

    def _body(self) -> Generator[None, None, SkillResult]:
        tool = self.tool or self.ctx.held
        if tool is None or tool is not self.ctx.held:
            raise SkillFailed("the hand holds no tool")
        if tool.join is None:
            raise SkillFailed(f"{tool.handle_name} holds no action part (join first)")
        if tool.broken is not None:
            raise SkillFailed(tool.broken)
        for body in self.prop.body_ids:
            tool.ignore_pair(tool.handle_id, body)
        stopped = None
        try:
            yield from _tasks()[self.task](self, tool, self.prop)
        except SkillFailed as failure:
            stopped = failure.reason
        finally:
            for body in self.prop.body_ids:
                tool.restore_pair(tool.handle_id, body)
        self.phase("letting the world settle")
        yield from self.wait(SETTLE_S)
        return self._verdict(tool, stopped)

    def _verdict(self, tool: HeldTool, stopped: str | None) -> SkillResult:
        """Judge by the prop's physical check, saying why the motion stopped if it did."""
        check = self.prop.check()
        self.measured.update(check.measured)
        self.measured["join_peak_load_n"] = tool.peak_load_n
        verdict = "success" if check.success else "failure"
        values = ", ".join(f"{k} {v:.3g}" for k, v in check.measured.items())
        reason = f"{values} (needs {check.threshold}): {verdict}"
        return self._outcome(check.success, reason if stopped is None else f"{stopped}; {reason}")

    def shape(self, tool: HeldTool) -> PartShape:
        """The action part measured in the hand frame now."""
        assert tool.join is not None
        return part_shape(tool, self.ctx.spec(tool.join.part_name))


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
