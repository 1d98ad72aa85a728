"""One wall-clock limit over a whole planning call: parsing, grounding and search.

``toolsmith plan --time-limit S`` starts a :class:`TimeLimit` before it parses anything; the
parser is checked right after each file (Lark's parse itself cannot be interrupted), grounding
polls it in its loops, and the search gets what is left. Running out raises
:class:`TimeLimitReached` naming the stage, which the caller turns into a TIMEOUT result, the
same outcome as a search that runs out of time.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping

from toolsmith.planner.errors import PlannerError

__all__ = ["TimeLimit", "TimeLimitReached"]


class TimeLimitReached(Exception):
    """The time limit passed before a stage finished (not bad input: a timeout).

    Attributes:
        stage: What was running: ``parsing``, ``grounding``, ...
        seconds: Time spent since the limit started.
        limit_s: The limit.
        counts: What the stage had done when it stopped (``{"operators instantiated": 1200}``).
    """

    def __init__(
        self, stage: str, seconds: float, limit_s: float, counts: Mapping[str, int] | None = None
    ) -> None:
        self.stage, self.seconds, self.limit_s = stage, seconds, limit_s
        self.counts = dict(counts or {})
        progress = ", ".join(f"{value} {what}" for what, value in self.counts.items())
        done = f"; {progress}" if progress else ""
        super().__init__(
            f"ran out of time while {stage} ({seconds:.3f} s of a {limit_s:g} s limit{done})"
        )


class TimeLimit:
    """A deadline on the monotonic clock, or none.

    Args:
        seconds: Time allowed from now; ``None`` for no limit.
        clock: The clock (``time.monotonic``; a test may pass its own).

    Raises:
        PlannerError: ``seconds`` is not a positive number.
    """

    def __init__(self, seconds: float | None, clock: Callable[[], float] = time.monotonic) -> None:
        if seconds is not None and not seconds > 0:
            raise PlannerError(f"time limit must be > 0 seconds, got {seconds}")
        self.seconds = seconds
        self._clock = clock
        self.started = clock()

    def elapsed(self) -> float:
        """Return the seconds since the limit started."""
        return self._clock() - self.started

    def remaining(self) -> float | None:
        """Return the seconds left (at least a microsecond), or ``None`` without a limit."""
        if self.seconds is None:
            return None
        return max(self.seconds - self.elapsed(), 1e-6)

    def expired(self) -> bool:
        """Return whether the limit has passed."""
        return self.seconds is not None and self.elapsed() > self.seconds

    def check(self, stage: str, counts: Mapping[str, int] | None = None) -> None:
        """Raise :class:`TimeLimitReached` if the limit has passed.

        Args:
            stage: What is running, for the message (``grounding``).
            counts: What it has done so far, for the message.
        """
        if self.seconds is not None and self.expired():
            raise TimeLimitReached(stage, self.elapsed(), self.seconds, counts)
