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

from collections.abc import Generator

from toolsmith.manipulation.errors import ManipulationError
from toolsmith.manipulation.skills.base import SkillFailed
from toolsmith.manipulation.skills.context import SkillContext
from toolsmith.manipulation.skills.motions import TASK_MOTIONS, TASK_PROPS
from toolsmith.manipulation.skills.results import SkillResult
from toolsmith.manipulation.skills.task_motion import MotionSkill
from toolsmith.manipulation.skills.tool import HeldTool

SETTLE_S = 0.5
"""Time the world is left to come to rest before the prop is checked, s."""


class UseSkill(MotionSkill):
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
            yield from TASK_MOTIONS[self.task](self, tool, self.prop)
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
