"""Driving a skill from a behaviour: a bounded number of physics steps a tick, timeout, stop.

A :class:`SkillRunner` starts a skill (the :class:`~manipulation.skills.Skill` protocol) and,
each tick, steps it ``steps_per_tick`` physics steps, counting the simulated time on the run's
clock. Past ``action_timeout_s`` of simulated time it cancels the skill, which brakes the arm
with a jerk-limited ruckig stop and ends "cancelled ...". :meth:`SkillRunner.stop` (a behaviour's
``terminate``: the tree moved on, for example on an abort) cancels and steps the brake to its
end, because a terminated behaviour is not ticked again and the arm must be left at rest.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from toolsmith.executive.behaviours.base import Services
    from toolsmith.manipulation.skills.results import Skill, SkillResult

STOP_LIMIT_STEPS = 2400
"""The most physics steps (10 s) a cancelled skill is given to come to rest."""


class SkillRunner:
    """Steps one skill on behalf of a behaviour.

    Args:
        skill: The skill, not yet started.
        services: The run's services (settings, clock, trace).
    """

    def __init__(self, skill: Skill, services: Services) -> None:
        self.skill = skill
        self.services = services
        self.timed_out = False
        self._counted = 0.0
        self._cancelled = False
        skill.start()

    def poll(self) -> SkillResult | None:
        """Advance the skill one tick's worth; return its result once it is done."""
        settings = self.services.settings
        done = self.skill.step(settings.steps_per_tick)
        self._count()
        if done:
            return self._finish()
        if not self._cancelled and self.skill.sim_time_s >= settings.action_timeout_s:
            self.timed_out = True
            self._cancel()
        return None

    def stop(self) -> SkillResult | None:
        """Cancel the skill and step it until the arm has stopped (bounded)."""
        if self.skill.result is not None:
            return self.skill.result
        self._cancel()
        for _ in range(STOP_LIMIT_STEPS):
            if self.skill.step(1):
                break
        self._count()
        return self._finish() if self.skill.result is not None else None

    def _cancel(self) -> None:
        if not self._cancelled:
            self.skill.cancel()
            self._cancelled = True

    def _count(self) -> None:
        """Add the simulated time since the last count to the run's clock."""
        now = self.skill.sim_time_s
        self.services.clock.add_sim(now - self._counted)
        self._counted = now

    def _finish(self) -> SkillResult:
        result = self.skill.result
        assert result is not None
        self.services.trace.emit(
            "trajectory",
            skill=self.skill.name,
            duration_s=round(result.sim_time_s, 4),
            success=result.success,
            cancelled=result.cancelled,
        )
        return result
