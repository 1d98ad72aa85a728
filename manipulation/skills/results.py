"""What a skill returns and how it is driven: ``SkillResult``, ``CancelToken``, ``Skill``.

A skill is polled: ``start()`` once, then ``step(n)`` advances the simulation by at most ``n``
physics steps (planning happens inside a step) and returns True when the skill is done, after
which ``result`` holds its :class:`SkillResult`. ``cancel()`` asks the skill to stop: the arm
brakes with a jerk-limited ruckig motion from its measured state (``TrajectoryExecutor.cancel``)
and the skill ends with ``success=False`` and a reason that starts with ``"cancelled"``.
:func:`run_skill` drives a skill to the end, checking a :class:`CancelToken` every step.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    from toolsmith.manipulation.skills.tool import HeldTool
    from toolsmith.worlds.spectrometer import SpectrumReading


class SkillFailed(Exception):
    """An expected failure inside a skill body; ``step`` turns it into a ``SkillResult``."""

    def __init__(self, reason: str, measured: Mapping[str, float] | None = None) -> None:
        """Record the reason and the measurements so far."""
        super().__init__(reason)
        self.reason = reason
        self.measured = dict(measured or {})


CANCELLED = "cancelled"
"""Every reason of a cancelled skill starts with this word."""


@dataclass(frozen=True)
class SkillResult:
    """The outcome of a skill: an expected failure is a result, not an exception.

    Attributes:
        success: whether the skill achieved its goal.
        reason: what happened, for people and logs (never empty).
        measured: quantity name -> value (units in the names), e.g. ``nail_depth_mm``.
        duration_s: wall-clock time the skill took, s.
        sim_time_s: simulated time the skill took, s.
        spectrum: the reading of a scan, else None.
        tool: the held tool of a join (also after a failed join, when the handle is still
            held), else None.
    """

    success: bool
    reason: str
    measured: Mapping[str, float] = field(default_factory=dict)
    duration_s: float = 0.0
    sim_time_s: float = 0.0
    spectrum: SpectrumReading | None = None
    tool: HeldTool | None = None

    def __post_init__(self) -> None:
        """Check the types, a non-empty reason and finite measurements; freeze ``measured``."""
        if not isinstance(self.success, bool):
            raise ValueError(f"SkillResult.success: expected a bool, got {self.success!r}")
        if not self.reason:
            raise ValueError("SkillResult.reason must not be empty")
        measured = {str(k): float(v) for k, v in self.measured.items()}
        bad = sorted(k for k, v in measured.items() if not math.isfinite(v))
        if bad:
            raise ValueError(f"SkillResult.measured: non-finite values for {bad}")
        if self.duration_s < 0.0 or self.sim_time_s < 0.0:
            raise ValueError("SkillResult: durations must be >= 0")
        object.__setattr__(self, "measured", MappingProxyType(measured))

    @property
    def cancelled(self) -> bool:
        """Whether the skill ended because it was cancelled."""
        return self.reason.startswith(CANCELLED)

    @property
    def real_time_factor(self) -> float:
        """Simulated time per wall-clock second (0 when no time was measured)."""
        return self.sim_time_s / self.duration_s if self.duration_s > 0.0 else 0.0


class CancelToken:
    """A flag a caller sets to stop a running skill, optionally after some simulated time."""

    def __init__(self, after_sim_s: float | None = None) -> None:
        """Create an unset token.

        Args:
            after_sim_s: cancel by itself once :func:`run_skill` has simulated this long, s.

        Raises:
            ValueError: when ``after_sim_s`` is negative.
        """
        if after_sim_s is not None and not after_sim_s >= 0.0:
            raise ValueError(f"after_sim_s must be >= 0, got {after_sim_s}")
        self.after_sim_s = after_sim_s
        self._cancelled = False

    def cancel(self) -> None:
        """Ask the skill to stop."""
        self._cancelled = True

    def due(self, sim_time_s: float) -> bool:
        """Return whether the skill should stop now, ``sim_time_s`` into it."""
        if self.after_sim_s is not None and sim_time_s >= self.after_sim_s:
            self._cancelled = True
        return self._cancelled

    @property
    def cancelled(self) -> bool:
        """Whether the token has been set."""
        return self._cancelled


class Skill(Protocol):
    """A robot skill driven one simulation step (or a few) at a time."""

    name: str

    def start(self) -> None:
        """Begin the skill (cheap; planning happens in ``step``)."""
        ...

    def step(self, max_steps: int = 1) -> bool:
        """Advance by at most ``max_steps`` physics steps; return True when done."""
        ...

    def cancel(self) -> None:
        """Stop smoothly at the next step."""
        ...

    @property
    def sim_time_s(self) -> float:
        """Simulated time spent so far, s."""
        ...

    @property
    def result(self) -> SkillResult | None:
        """The outcome once done, else None."""
        ...


def run_skill(
    skill: Skill,
    token: CancelToken | None = None,
    on_step: Callable[[float], None] | None = None,
) -> SkillResult:
    """Run ``skill`` to the end, checking ``token`` before every physics step.

    Args:
        skill: the skill (not yet started).
        token: cancels the skill when set (or when its ``after_sim_s`` has passed).
        on_step: called with the skill's simulated time after every step (e.g. to record).

    Returns:
        The skill's result.
    """
    skill.start()
    cancelling = False
    while not skill.step(1):
        if on_step is not None:
            on_step(skill.sim_time_s)
        if token is not None and not cancelling and token.due(skill.sim_time_s):
            skill.cancel()
            cancelling = True
    result = skill.result
    assert result is not None
    return result
