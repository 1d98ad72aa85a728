"""Cleaning tool motions: ``rake`` items into the zone, ``squeegee`` dirt off the pane.

Both turn the tool so its action part hangs below the grip (a blade at the bottom of the tool)
with its widest horizontal extent across the stroke, and work in a fixed number of parallel
strokes: a person rakes or wipes a region in a few passes, and a narrow tool covers less of it.

rake: :data:`RAKE_PASSES` pulls, the middle one first, then its neighbours 10 cm to each side.
Each puts the head down 1.5 cm beyond the scatter region's far edge, 2 mm above the table,
pulls it along ``RakeZoneProp.pull_direction`` until the items pushed ahead of it reach the
zone's middle, and lifts it away.

squeegee: :data:`WIPE_PASSES` strokes, the middle lane first, then 8.5 cm to each side. Each
presses the blade 2 mm into the pane's top (the hand's 10 N bound limits the pressure) just
inside its near edge and draws it along the pane's x axis until the blade's front is 2.5 cm
past the far edge, pushing the dirt off.
"""

from __future__ import annotations

from collections.abc import Generator, Sequence

import numpy as np
from numpy.typing import NDArray

from toolsmith.manipulation.skills.base import SkillFailed
from toolsmith.manipulation.skills.geometry import horizontal, matrix, up
from toolsmith.manipulation.skills.task_motion import (
    LEANS_RAD,
    MotionSkill,
    across,
    hanging,
    leaned,
)
from toolsmith.manipulation.skills.tool import HeldTool
from toolsmith.manipulation.skills.transport import carry, placed
from toolsmith.worlds.props.base import Prop
from toolsmith.worlds.props.pane import PaneProp
from toolsmith.worlds.props.rake_zone import RakeZoneProp

RAKE_PASSES: tuple[float, ...] = (0.0, -0.1, 0.1)
"""Lateral offsets (m) of the rake's pulls from the scatter region's middle line."""

WIPE_PASSES: tuple[float, ...] = (0.0, -0.085, 0.085)
"""Lateral offsets (m) of the squeegee's strokes from the pane's middle line."""

STROKE_SPEED = 0.3
"""Share of the joint limits for the strokes along the surface."""

PAST_EDGE_M = 0.025
"""The squeegee's front ends this far past the pane's far edge, m."""

HOVER_M = 0.05
"""Height of the blade above the surface between strokes, m."""


def rake(skill: MotionSkill, tool: HeldTool, zone: Prop) -> Generator[None, None, None]:
    """Pull the items into the zone in a few passes."""
    assert isinstance(zone, RakeZoneProp)
    prm = zone.params
    pull = np.asarray(zone.pull_direction(), dtype=np.float64)
    shape = skill.shape(tool)
    frame = across(shape, hanging(tool.hand_frame()[1], shape), pull)
    far = np.asarray(zone.target_position()) - pull * 0.015 + up(0.002)
    reach = float((np.asarray(zone.zone_centre()) - far) @ pull) - prm.item_size_m / 2.0
    lanes = [far + _lateral(pull) * offset for offset in RAKE_PASSES]
    yield from _strokes(skill, tool, frame, pull, lanes, pull * reach, "raking")


def squeegee(skill: MotionSkill, tool: HeldTool, pane: Prop) -> Generator[None, None, None]:
    """Wipe the pane in a few parallel strokes."""
    assert isinstance(pane, PaneProp)
    prm = pane.params
    stroke = matrix(pane.pose.quaternion)[:, 0]
    shape = skill.shape(tool)
    frame = across(shape, hanging(tool.hand_frame()[1], shape), stroke)
    near = np.asarray(pane.target_position()) + stroke * 0.005 - up(0.002)
    lanes = [near + _lateral(stroke) * offset for offset in WIPE_PASSES]
    depth = shape.width(frame, stroke)
    travel = stroke * (prm.pane_length_m - depth + PAST_EDGE_M)
    yield from _strokes(skill, tool, frame, -stroke, lanes, travel, "wiping")


def _strokes(
    skill: MotionSkill,
    tool: HeldTool,
    frame: NDArray[np.float64],
    face: NDArray[np.float64],
    starts: Sequence[NDArray[np.float64]],
    travel: NDArray[np.float64],
    verb: str,
) -> Generator[None, None, None]:
    """Make one stroke from each start, drawing the part's ``face`` side along the surface.

    For each start the part's lowest front toward ``face`` is brought above it, lowered onto
    it, drawn by ``travel`` and lifted. Each stroke is planned whole before it runs; when a
    tool too long to hang straight cannot reach it, the tool leans toward the robot.
    """
    hover = up(HOVER_M)
    toward = horizontal(-np.asarray(starts[0]))
    frames = [leaned(frame, toward, angle) for angle in LEANS_RAD]
    lean = 0
    skill.phase(f"{verb}: carrying the tool over")
    point = skill.shape(tool).leading(frames[0], face)
    yield from carry(skill, placed(frames[0], point, starts[0] + hover, skill.keyframe().yaw))
    for k, start in enumerate(starts):
        skill.phase(f"{verb}: stroke {k + 1} of {len(starts)}")
        while True:
            point = skill.shape(tool).leading(frames[lean], face)
            yaw = skill.keyframe().yaw
            targets = [start + hover, start, start + travel, start + travel + hover]
            speeds = [0.5, 0.3, STROKE_SPEED, 0.5]
            moves = [
                (placed(frames[lean], point, t, yaw), v)
                for t, v in zip(targets, speeds, strict=True)
            ]
            chain = skill.plan_chain(moves)
            if not isinstance(chain, str):
                break
            if lean + 1 == len(frames):
                raise SkillFailed(f"{skill.phase_name}: {chain}")
            lean += 1
        for motion in chain:
            yield from skill.execute(motion)


def _lateral(direction: NDArray[np.float64]) -> NDArray[np.float64]:
    """The horizontal unit vector to the left of ``direction``."""
    side = np.cross([0.0, 0.0, 1.0], direction)
    return np.asarray(side / np.linalg.norm(side), dtype=np.float64)
