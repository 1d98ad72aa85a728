"""``scan(object)``: hold the spectrometer over an object and read its spectrum.

The spectrometer is modelled as a sensor in the hand looking straight down from the grasp
frame. The arm moves (collision-free, timed by toppra) so the hand points down
:data:`SCAN_STANDOFF_M` above the top of the object's bounding box, over a point of the object's
own surface (the one nearest the centre of its bounding box: a comb or a ring has nothing at its
centre), and holds still for :data:`DWELL_S`. A ray cast straight down from the hand must then
hit the object within :data:`SCAN_RANGE_M`; the material of the body it hits (its catalogue
spec's true material) is what the sensor reads: ``SpectrumSensor.read(material, name)``.
Otherwise the scan fails with "spectrometer not over <object>".
"""

from __future__ import annotations

from collections.abc import Generator

import numpy as np
import pybullet as p
from numpy.typing import NDArray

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
    """Read the spectrum of object ``name``; the result carries the ``SpectrumReading``."""

    name = "scan"

    def __init__(
        self, ctx: SkillContext, name: str, offset_m: tuple[float, float] = (0.0, 0.0)
    ) -> None:
        """Check the name and that the context has a spectrometer.

        Args:
            ctx: the world.
            name: the object to scan.
            offset_m: where the hand goes, relative to the object's centre in x and y (m);
                (0, 0) is over it.

        Raises:
            ManipulationError: on an unknown object or a context without a spectrometer.
        """
        super().__init__(ctx)
        self.body_id = ctx.body(name)
        self.target_name = name
        self.offset_m = offset_m
        if ctx.spectrometer is None:
            raise ManipulationError("scan: the skill context has no spectrometer")

    def _body(self) -> Generator[None, None, SkillResult]:
        ctx = self.ctx
        if ctx.held is not None:
            raise SkillFailed(f"the hand holds {ctx.held.handle_name}; cannot scan")
        self.phase(f"moving the spectrometer over {self.target_name}")
        low, high = (
            np.asarray(v) for v in p.getAABB(self.body_id, -1, physicsClientId=ctx.client_id)
        )
        centre = (low + high) / 2.0 + [self.offset_m[0], self.offset_m[1], 0.0]
        if self.offset_m == (0.0, 0.0):
            centre[:2] = self._surface_point(low, high)
        hand = make_pose((centre[0], centre[1], high[2] + SCAN_STANDOFF_M), top_down(0.0))
        plan = ctx.motion.to_pose(hand)
        if plan.trajectory is None:
            raise SkillFailed(f"cannot reach above {self.target_name}: {plan.reason}")
        yield from self.execute(PlannedMotion(plan.trajectory, None, plan.reason))
        self.phase(f"reading {self.target_name}")
        yield from self.wait(DWELL_S)
        return self._read()

    def _surface_point(
        self, low: NDArray[np.float64], high: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """The grid point (xy, m, world) nearest the box's centre whose ray down hits the object.

        Falls back to the centre when no grid ray hits it (the read then reports what it sees).
        """
        ctx = self.ctx
        xs = np.linspace(low[0], high[0], SURFACE_GRID)
        ys = np.linspace(low[1], high[1], SURFACE_GRID)
        grid = np.array([(x, y) for x in xs for y in ys])
        centre = (low[:2] + high[:2]) / 2.0
        top, bottom = high[2] + SCAN_STANDOFF_M, low[2] - 0.01
        starts = [(x, y, top) for x, y in grid]
        ends = [(x, y, bottom) for x, y in grid]
        hits = p.rayTestBatch(starts, ends, physicsClientId=ctx.client_id)
        on_object = [i for i, hit in enumerate(hits) if hit[0] == self.body_id]
        if not on_object:
            return centre
        best = min(on_object, key=lambda i: float(np.linalg.norm(grid[i] - centre)))
        return np.asarray(grid[best], dtype=np.float64)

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
        if hit != self.target_name:
            seen = "nothing" if body < 0 else ctx.describe(body)
            return self._outcome(
                False, f"spectrometer not over {self.target_name} (it sees {seen})"
            )
        assert ctx.spectrometer is not None
        material = ctx.spec(hit).material
        reading = ctx.spectrometer.read(material, hit)
        self.measured["spectrum_values"] = float(reading.values.size)
        return self._outcome(
            True,
            f"scanned {hit} from {100 * distance:.1f} cm: {reading.values.size} values",
            spectrum=reading,
        )
