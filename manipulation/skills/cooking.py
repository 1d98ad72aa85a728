"""Cooking tool motions: ``flip`` the egg in the pan, ``scoop`` beans from the pot to the bowl.

flip: the action part (the blade) is levelled (its thinnest axis vertical) and pitched 8
degrees nose down along the slide direction, set on the pan floor (pressed 1 mm into it when
the egg lies off centre) before the egg and slid under it until the blade's leading edge nears
the far wall, where the egg rides up onto the blade.
The blade is lifted 6 cm and levelled, then turned over by half a turn about the slide
direction through the egg's centre (a quick flick of the virtual wrist, 0.5 s), and pulled away.

scoop: the bowl is turned so its opening faces the sweep direction, set 1 mm above the pot
floor against one wall and swept across to the other, gathering beans; it is turned upright
while it rises back to the pot's middle, carried over the serving bowl and tilted 100 degrees
toward the robot (so the hand stays in reach) to pour.

The pan, the pot and the serving bowl are fixed bodies: the robot is told their places and
dimensions (their props' poses and parameters). The egg moves (a failed flip leaves it
elsewhere): flip aims at it as perceived (``SkillContext.prop_target``), the simulator's truth
only where the context may aim at it; once the blade has lifted it, the egg is where the blade
carried it (:func:`_on_the_blade`; the truth where the context aims at the truth).
"""

from __future__ import annotations

import math
from collections.abc import Generator

import numpy as np
from numpy.typing import NDArray

from toolsmith.manipulation.skills.geometry import (
    DOWN,
    axis_angle,
    horizontal,
    matrix,
    rotation_between,
    up,
)
from toolsmith.manipulation.skills.shape import PartShape
from toolsmith.manipulation.skills.task_motion import MotionSkill, comfortable_heading, yawed
from toolsmith.manipulation.skills.tool import HeldTool
from toolsmith.manipulation.skills.transport import COMFORT_RADIUS_M, carry, placed
from toolsmith.worlds.props.base import Prop
from toolsmith.worlds.props.pan import PanProp
from toolsmith.worlds.props.pot import PotProp

BLADE_PITCH_RAD = math.radians(8.0)
BLADE_CLEAR_M = 0.0004
"""The blade's lowest point is aimed this far above the pan floor for an egg in the middle, m."""
BLADE_PRESS_M = 0.001
"""For an egg lying more than :data:`OFF_CENTRE_M` off the pan's centre (where a failed
attempt may leave it), the blade's lowest point is aimed this far below the pan floor, m: the
arm's compliance keeps its edge pressed on the floor, so it gets under the egg rather than
standing it on edge against the wall (``benchmarks/flip_robustness.py`` measures it). Pressed
for an egg in the middle, the default scenario's flip failed."""
OFF_CENTRE_M = 0.01
"""How far off the pan's centre an egg must lie for the blade to be pressed, m."""
START_PITCH_RAD = math.radians(25.0)
"""The blade starts steep, so its trailing end clears the pan wall, and flattens as it slides."""
STEEP_SLIDE_M = 0.04
"""The blade slides this far steep (its tail comes inside the wall), then as far flattening."""
FLIP_LIFT_M = 0.06
FLIP_WRIST_SCALE = 8.0
"""The flick turns the virtual wrist at up to eight times its usual limits (24 rad/s, a cook's
flick; the Panda's own last joint turns at most 2.6 rad/s). It rolls the blade's right edge
(seen along the slide) up: the other way the egg slides off unturned in these tests."""

POUR_RAD = math.radians(100.0)


def _level(frame: NDArray[np.float64], shape: PartShape) -> NDArray[np.float64]:
    """Return ``frame`` turned (least) so the part's thinnest axis is vertical."""
    thin = frame @ shape.thin_axis()
    vertical = np.array([0.0, 0.0, 1.0 if thin[2] >= 0.0 else -1.0])
    return rotation_between(thin, vertical) @ frame


def _slide_direction(
    frame: NDArray[np.float64], shape: PartShape, where: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Return the horizontal direction from the grip to the part.

    When the tool points down, the direction from the robot base to ``where`` instead.
    """
    reach = frame @ shape.centre
    if math.hypot(reach[0], reach[1]) > 0.3 * float(np.linalg.norm(reach)):
        return horizontal(reach)
    return horizontal(where)


def _pitched(
    level: NDArray[np.float64], slide: NDArray[np.float64], angle: float
) -> NDArray[np.float64]:
    """Return ``level`` pitched nose down by ``angle`` (rad) along ``slide``."""
    return rotation_between(slide, slide * math.cos(angle) + DOWN * math.sin(angle)) @ level


def flip(skill: MotionSkill, tool: HeldTool, pan: Prop) -> Generator[None, None, None]:
    """Slide under the egg against the wall, lift, turn it over, pull away."""
    assert isinstance(pan, PanProp)
    skill.phase("levelling the blade over the pan")
    shape = skill.shape(tool)
    level = _level(tool.hand_frame()[1], shape)
    heading = _slide_direction(level, shape, np.asarray(pan.pose.position))
    reach = float(np.linalg.norm((level @ shape.leading(level, heading))[:2]))
    slide = comfortable_heading(skill.ctx.prop_target(pan), reach, heading)
    level = yawed(level, math.atan2(slide[1], slide[0]) - math.atan2(heading[1], heading[0]))
    yield from _slide_under(skill, tool, pan, level, slide)
    skill.phase("turning the egg over")
    carried = _on_the_blade(pan, slide)
    yield from _turn_over(skill, skill.ctx.prop_carried(pan, carried))
    skill.phase("pulling the blade away")
    yield from skill.move([skill.keyframe().moved(-slide * 0.12 + up(0.05))], speed=0.4)


def _slide_under(
    skill: MotionSkill,
    tool: HeldTool,
    pan: PanProp,
    level: NDArray[np.float64],
    slide: NDArray[np.float64],
) -> Generator[None, None, None]:
    """Set the blade steep before the egg, slide it flattening toward the far wall, lift it."""
    prm = pan.params
    centre = np.asarray(pan.pose.position)
    egg = skill.ctx.prop_target(pan)
    off_centre = float(np.linalg.norm((egg - centre)[:2])) > OFF_CENTRE_M
    aim = -BLADE_PRESS_M if off_centre else BLADE_CLEAR_M
    floor = np.array([centre[0], centre[1], centre[2] + prm.base_thickness_m + aim])
    start = np.array([egg[0], egg[1], floor[2]]) - slide * (prm.pancake_radius_m + 0.015)
    steep = _pitched(level, slide, START_PITCH_RAD)
    lead = skill.shape(tool).leading(steep, slide)
    yield from carry(skill, placed(steep, lead, start + up(0.04), skill.keyframe().yaw))
    skill.phase("sliding under the egg")
    lead = skill.shape(tool).leading(steep, slide)
    yaw = skill.keyframe().yaw
    yield from skill.move([placed(steep, lead, start, yaw)], speed=0.15)
    wall = floor + slide * (prm.pan_radius_m - prm.wall_thickness_m - 0.004)
    flat = _pitched(level, slide, BLADE_PITCH_RAD)
    flat_lead = skill.shape(tool).leading(flat, slide)
    clear = start + slide * STEEP_SLIDE_M
    path = [
        placed(steep, lead, clear, yaw),
        placed(flat, flat_lead, clear + slide * STEEP_SLIDE_M, yaw),
        placed(flat, flat_lead, wall, yaw),
    ]
    yield from skill.move(path, speed=0.12)
    skill.phase("lifting the egg")
    lifted = wall - slide * 0.02 + up(FLIP_LIFT_M)
    yield from skill.move([placed(level, flat_lead, lifted, skill.keyframe().yaw)], speed=0.15)


def _on_the_blade(pan: PanProp, slide: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return where the lifted blade holds the egg, (3,) world frame, m (told pan dimensions).

    The slide pushes the egg against the far wall, its centre one egg radius inside the wall
    along ``slide``, on the blade; the lift moves it 2 cm back and :data:`FLIP_LIFT_M` up.
    """
    prm = pan.params
    centre = np.asarray(pan.pose.position)
    inner = prm.pan_radius_m - prm.wall_thickness_m
    rest = prm.base_thickness_m + prm.pancake_thickness_m / 2
    along = slide * (inner - prm.pancake_radius_m - 0.02)
    return np.asarray(centre + along + up(rest + FLIP_LIFT_M), dtype=np.float64)


def _turn_over(skill: MotionSkill, egg: NDArray[np.float64]) -> Generator[None, None, None]:
    """Roll the blade half a turn about the line from the hand through the egg (a flick)."""
    kf = skill.keyframe()
    axis = egg - np.asarray(kf.position)
    if float(np.linalg.norm(axis)) < 0.05:
        axis = horizontal(axis)
    axis /= np.linalg.norm(axis)
    turns = [kf.turned(axis_angle(axis, -math.pi * k / 6), egg) for k in range(1, 7)]
    yield from skill.move(turns, speed=1.0, wrist_scale=FLIP_WRIST_SCALE)


def scoop(skill: MotionSkill, tool: HeldTool, pot: Prop) -> Generator[None, None, None]:
    """Sweep the pot floor with the bowl's opening leading, turn it up, pour over the bowl."""
    assert isinstance(pot, PotProp)
    skill.phase("setting the ladle into the pot")
    shape = skill.shape(tool)
    frame = tool.hand_frame()[1]
    opening = _opening(shape)
    sweep = _sweep_direction(frame, shape, pot)
    upright = rotation_between(frame @ opening, up(1.0)) @ frame
    facing = rotation_between(upright @ opening, sweep) @ upright
    yield from _sweep(skill, tool, pot, facing, sweep)
    skill.phase("lifting the beans")
    prm = pot.params
    centre = np.asarray(pot.pose.position)
    middle = np.array([centre[0], centre[1], centre[2] + prm.wall_m + 0.001])
    kf = skill.keyframe()
    back = skill.shape(tool).extreme(facing, -sweep)
    end = kf.frame()[0] + kf.frame()[1] @ back
    half_up = rotation_between(facing @ opening, sweep + up(1.0)) @ facing
    low = shape.lowest(upright)
    rise = [
        placed(half_up, back, end + up(0.01) - sweep * 0.01, kf.yaw),
        placed(upright, low, middle + up(0.015), kf.yaw),
        placed(upright, low, middle + up(prm.pot_height_m + 0.05), kf.yaw),
    ]
    yield from skill.move(rise, speed=0.4)
    skill.phase("pouring into the bowl")
    yield from _pour(skill, tool, pot, upright)


def _sweep(
    skill: MotionSkill,
    tool: HeldTool,
    pot: PotProp,
    facing: NDArray[np.float64],
    sweep: NDArray[np.float64],
) -> Generator[None, None, None]:
    """Set the bowl, mouth leading, against one wall on the pot floor; sweep it to the other."""
    prm = pot.params
    shape = skill.shape(tool)
    centre = np.asarray(pot.pose.position)
    half = prm.pot_inner_m / 2.0
    back = shape.extreme(facing, -sweep)
    start = np.array([centre[0], centre[1], 0.0]) - sweep * (half - 0.003)
    lift = float((facing @ (back - shape.lowest(facing)))[2])
    start[2] = centre[2] + prm.wall_m + 0.001 + lift
    yield from carry(skill, placed(facing, back, start + up(0.03), skill.keyframe().yaw))
    skill.phase("sweeping the pot floor")
    back = skill.shape(tool).extreme(facing, -sweep)
    yield from skill.move([placed(facing, back, start, skill.keyframe().yaw)], speed=0.15)
    end = start + sweep * (2 * half - shape.width(facing, sweep) - 0.006)
    yield from skill.move([placed(facing, back, end, skill.keyframe().yaw)], speed=0.12)


def _pour(
    skill: MotionSkill, tool: HeldTool, pot: PotProp, upright: NDArray[np.float64]
) -> Generator[None, None, None]:
    """Carry the upright bowl over the serving bowl and tip it toward the robot."""
    bowl = np.asarray(pot.bowl_position())
    low = skill.shape(tool).lowest(upright)
    yield from carry(skill, placed(upright, low, bowl + up(0.04), skill.keyframe().yaw), speed=0.3)
    kf = skill.keyframe()
    axis = np.cross([0.0, 0.0, 1.0], horizontal(-bowl))
    pivot = kf.frame()[0] + kf.frame()[1] @ skill.shape(tool).centre
    yield from skill.move([kf.turned(axis_angle(axis, POUR_RAD), pivot)], speed=0.4)
    yield from skill.wait(0.5)


def _opening(shape: PartShape) -> NDArray[np.float64]:
    """Return the part's opening direction in ``M`` (a bowl's mouth).

    It lies along the thinnest axis, toward the side of the centre of mass on which the
    bounding-box centre lies.
    """
    axis = shape.thin_axis()
    return axis if float((shape.centre - shape.origin) @ axis) >= 0.0 else -axis


def _sweep_direction(
    frame: NDArray[np.float64], shape: PartShape, pot: PotProp
) -> NDArray[np.float64]:
    """Return the sweep direction, along one of the square pot's sides.

    The hand, ahead of the bowl at the tool's reach, ends nearest the comfortable radius from
    the robot.
    """
    centre = np.asarray(pot.pose.position)
    sides = matrix(pot.pose.quaternion)
    reach = float(np.linalg.norm(frame @ shape.centre))
    options = []
    for k, direction in enumerate((sides[:, 0], sides[:, 1], -sides[:, 0], -sides[:, 1])):
        hand = centre + direction * reach
        options.append((abs(math.hypot(hand[0], hand[1]) - COMFORT_RADIUS_M), k, direction))
    return np.asarray(min(options, key=lambda o: (o[0], o[1]))[2], dtype=np.float64)
