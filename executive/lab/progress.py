"""The progress bar of the long commands: suite build, suite faults and bench sim.

Done of total and the time left, on a rich console (stderr).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class SceneEvent:
    """Progress of a command that works scene by scene (suite build, suite faults).

    Attributes:
        kind: What happened; each command names its kinds (``scene`` and ``failed`` end a scene).
        scene: The scene's name.
        detail: For people: what was tried and how it went, or the reason.
    """

    kind: str
    scene: str
    detail: str


def progress_bar(console: Any) -> Any:
    """Return a ``rich.progress.Progress`` with a description, a bar, N/M done and time left."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    columns = ("[progress.description]{task.description}", BarColumn(), MofNCompleteColumn(),
               TimeRemainingColumn())  # fmt: skip
    return Progress(*columns, console=console, transient=False)
