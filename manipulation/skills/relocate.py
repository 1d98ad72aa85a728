"""``relocate(name, xy)``: pick an object up and set it down elsewhere on the table, then go home.

The recovery move of an execution failure: an object in the way of a grasp or a swing is moved
to a free spot (the executive picks the spot from what the camera sees). The object is taken as
a handle is (:func:`~.hold.grasp_handle`: top-down, across its long axis, the next grasp points
when the fingers cannot descend) and set down by the release's carry (:class:`~.release.
ReleaseSkill`): turned as it was, moved to ``xy``, raised until its lowest point is 1 cm above
the table, let go. The arm then returns home. The move succeeds when the object ends within
:data:`ON_TARGET_M` of the spot and the arm is home. Expected failures are results: an object
the fingers cannot grip, or a spot the arm cannot carry it to (it is then let go where it is).
"""

from __future__ import annotations

import math
from collections.abc import Generator

import numpy as np

from toolsmith.manipulation.skills.context import SkillContext
from toolsmith.manipulation.skills.geometry import Frame, body_pose
from toolsmith.manipulation.skills.hold import grasp_handle
from toolsmith.manipulation.skills.release import ReleaseSkill
from toolsmith.manipulation.skills.results import SkillResult

ON_TARGET_M = 0.05
"""The object must end within this distance of the spot (m, horizontally) for the move to
count as done."""


class RelocateSkill(ReleaseSkill):
    """Move object ``name`` to ``xy_m`` on the table (same turn), then return the arm home.

    Args:
        ctx: The skill context (the hand must be empty).
        name: The object to move.
        xy_m: Where its origin goes, (x, y) in the world frame, m.

    Raises:
        ManipulationError: An unknown object.
        ValueError: ``xy_m`` is not two finite numbers.
    """

    name = "relocate"

    def __init__(self, ctx: SkillContext, name: str, xy_m: tuple[float, float]) -> None:
        ctx.body(name)
        if len(xy_m) != 2 or not all(math.isfinite(v) for v in xy_m):
            raise ValueError(f"relocate {name!r}: expected (x, y) finite, got {xy_m!r}")
        super().__init__(ctx)
        self.target_name = name
        self.xy_m = (float(xy_m[0]), float(xy_m[1]))

    def _body(self) -> Generator[None, None, SkillResult]:
        if self.ctx.held is not None:
            return self._outcome(False, f"the hand holds {self.ctx.held.handle_name}")
        name = self.target_name
        position, rotation = self.ctx.frame_of(name)
        goal: Frame = (np.array([*self.xy_m, float(position[2])]), rotation)
        self.rest_poses = {name: goal}
        held = yield from grasp_handle(self, name)
        notes = yield from self._set_down(held)
        home, at_home = yield from self._go_home()
        now = body_pose(self.ctx.client_id, self.ctx.body(name))[0]
        off = float(np.linalg.norm(now[:2] - np.asarray(self.xy_m)))
        self.measured["moved_m"] = float(np.linalg.norm(now[:2] - position[:2]))
        self.measured["off_target_m"] = off
        there = off <= ON_TARGET_M
        where = "there" if there else f"{100 * off:.0f} cm off the spot"
        return self._outcome(at_home and there,
                             "; ".join([f"picked {name} up", *notes, where, home]))  # fmt: skip
