"""Counters a search keeps while it runs."""

from __future__ import annotations

import time
from dataclasses import dataclass, field


@dataclass
class SearchStatistics:
    """Search effort, filled in by a search function.

    Attributes:
        expanded: Nodes whose successors were generated.
        generated: Successor nodes created.
        evaluated: Heuristic evaluations.
        seconds: Wall time of the search, set when it ends.

    """

    expanded: int = 0
    generated: int = 0
    evaluated: int = 0
    seconds: float = 0.0
    started: float = field(default_factory=time.perf_counter, repr=False)

    def stop(self) -> None:
        """Record the elapsed wall time since the statistics were created."""
        self.seconds = time.perf_counter() - self.started


class Deadline:
    """A wall-clock limit that a search polls between expansions.

    Args:
        seconds: Time allowed from now; ``None`` for no limit.

    """

    def __init__(self, seconds: float | None) -> None:
        self.at = None if seconds is None else time.perf_counter() + seconds
        self.expired = False

    def passed(self) -> bool:
        """Return whether the limit has passed (and remember that it did)."""
        if self.at is not None and time.perf_counter() > self.at:
            self.expired = True
        return self.expired
