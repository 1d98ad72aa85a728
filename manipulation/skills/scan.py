"""``scan(object, target)``: hold the spectrometer over a point of an object and read a spectrum.

The spectrometer is modelled as a sensor in the hand looking straight down from the grasp
frame. The arm moves (collision-free, timed by toppra) so the hand points down
:data:`SCAN_STANDOFF_M` above the target: a point the caller chose on the object's seen surface
(x, y) and the top of the object as seen (z); the executive takes both from the camera's cloud.
The hand holds still for :data:`DWELL_S`, then a ray cast straight down from the hand reads the
first body it hits within :data:`SCAN_RANGE_M`: a catalogue object's spectrum
(``SpectrumSensor.read(material, name)`` of that body's true material, the simulated sensor)
is the reading, attributed to the object the scan was for, whichever object it hit (a scan aimed
off a small object reads its neighbour: ``measured["read_other_object"]`` is 1 then, for the
outcome's scoring only). Over the table, a prop or nothing the scan fails with "spectrometer not
over <object>". :func:`true_scan_target` is the target from the simulator's truth, for skill
tests and benchmarks, not the robot.
"""

from __future__ import annotations

from collections.abc import Generator

import numpy as np
import pybullet as p

from toolsmith.manipulation.errors import ManipulationError
from toolsmith.manipulation.kinematics import current_end_effector_pose
from toolsmith.manipulation.skills.base import SkillBase, SkillFailed
from toolsmith.manipulation.skills.context import SkillContext
from toolsmith.manipulation.skills.geometry import make_pose, top_down, up
from toolsmith.manipulation.skills.keyframes import PlannedMotion
from toolsmith.manipulation.skills.results import SkillResult

SCAN_STANDOFF_M = 0.05
"""Height of the hand above the top of the object while scanning, m."""

SCAN_RANGE_M = 0.10
"""The sensor sees surfaces at most this far below the hand, m."""

SURFACE_GRID = 9
"""Rays per side of the grid cast over the bounding box to find the object's surface."""

DWELL_S = 0.2
"""Time the hand holds still over the object before the reading, s."""


class ScanSkill(SkillBase):
    """Read a spectrum over ``target_m`` for object ``name``; the result carries the reading."""

    name = "scan"

    def __init__(self, ctx: SkillContext, name: str, target_m: tuple[float, float, float]) -> None:
        """Check the name, the target and that the context has a spectrometer.

        Args:
            ctx: the world.
            name: the object the reading is for.
            target_m: where to read: (x, y) over the object's surface and z its top, world, m.

        Raises:
            ManipulationError: on an unknown object, a target that is not 3 finite numbers or a
                context without a spectrometer.
        """
        super().__init__(ctx)
        self.body_id = ctx.body(name)
        self.target_name = name
        if len(target_m) != 3 or not all(np.isfinite(v) for v in target_m):
            raise ManipulationError(f"scan {name!r}: target_m: expected 3 finite numbers")
        self.target_m = (float(target_m[0]), float(target_m[1]), float(target_m[2]))
        if ctx.spectrometer is None:
            raise ManipulationError("scan: the skill context has no spectrometer")

    def _body(self) -> Generator[None, None, SkillResult]:
        ctx = self.ctx
        if ctx.held is not None:
            raise SkillFailed(f"the hand holds {ctx.held.handle_name}; cannot scan")
        self.phase(f"moving the spectrometer over {self.target_name}")
        x, y, top = self.target_m
        hand = make_pose((x, y, top + SCAN_STANDOFF_M), top_down(0.0))
        plan = ctx.motion.to_pose(hand)
        if plan.trajectory is None:
            raise SkillFailed(f"cannot reach above {self.target_name}: {plan.reason}")
        yield from self.execute(PlannedMotion(plan.trajectory, None, plan.reason))
        self.phase(f"reading {self.target_name}")
        yield from self.wait(DWELL_S)
        return self._read()

    def _read(self) -> SkillResult:
        """Cast the sensor's ray and read the body it hits."""
        ctx = self.ctx
        origin = np.asarray(current_end_effector_pose(ctx.arm).position)
        end = origin - up(SCAN_RANGE_M)
        body, _, fraction, _, _ = p.rayTest(
            origin.tolist(), end.tolist(), physicsClientId=ctx.client_id
        )[0]
        distance = float(fraction) * SCAN_RANGE_M
        self.measured["sensor_distance_m"] = distance if body >= 0 else SCAN_RANGE_M
        hit = ctx.name_of(body) if body >= 0 else None
        if hit is None:
            seen = "nothing" if body < 0 else ctx.describe(body)
            return self._outcome(
                False, f"spectrometer not over {self.target_name} (it sees {seen})"
            )
        assert ctx.spectrometer is not None
        reading = ctx.spectrometer.read(ctx.spec(hit).material, hit)
        self.measured["spectrum_values"] = float(reading.values.size)
        self.measured["read_other_object"] = float(hit != self.target_name)
        return self._outcome(
            True,
            f"scanned {self.target_name} from {100 * distance:.1f} cm: "
            f"{reading.values.size} values",
            spectrum=reading,
        )


def true_scan_target(ctx: SkillContext, name: str) -> tuple[float, float, float]:
    """Return a scan target from the simulator's truth: for skill tests and benchmarks only.

    The point of a grid over the body's bounding box nearest its centre whose ray down hits the
    body (a comb or a ring has nothing at its centre; the centre when none does), at the box's
    top.
    """
    body = ctx.body(name)
    low, high = (np.asarray(v) for v in p.getAABB(body, -1, physicsClientId=ctx.client_id))
    xs = np.linspace(low[0], high[0], SURFACE_GRID)
    ys = np.linspace(low[1], high[1], SURFACE_GRID)
    grid = np.array([(x, y) for x in xs for y in ys])
    centre = (low[:2] + high[:2]) / 2.0
    top, bottom = high[2] + SCAN_STANDOFF_M, low[2] - 0.01
    starts = [(x, y, top) for x, y in grid]
    ends = [(x, y, bottom) for x, y in grid]
    hits = p.rayTestBatch(starts, ends, physicsClientId=ctx.client_id)
    on_object = [i for i, hit in enumerate(hits) if hit[0] == body]
    point = centre
    if on_object:
        point = grid[min(on_object, key=lambda i: float(np.linalg.norm(grid[i] - centre)))]
    return float(point[0]), float(point[1]), float(high[2])
