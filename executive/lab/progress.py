"""The progress bar of the long commands: suite build, suite faults, bench real and bench sim.

Done of total and the time left, on a rich console (stderr).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from types import TracebackType
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rich.console import Console
    from rich.progress import Progress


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


def progress_bar(console: Console) -> Progress:
    """Return a ``rich.progress.Progress`` with a description, a bar, N/M done and time left.

    Args:
        console: Where the bar is drawn (stderr).
    """
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    columns = ("[progress.description]{task.description}", BarColumn(), MofNCompleteColumn(),
               TimeRemainingColumn())  # fmt: skip
    return Progress(*columns, console=console, transient=False)


class CaseProgress:
    """A progress bar of cases with the time left; entering it gives ``advance(label)``."""

    def __init__(self, console: Console, total: int, completed: int) -> None:
        """Prepare the bar.

        Args:
            console: Where the bar is drawn (stderr).
            total: Cases in all.
            completed: Cases already done (a resumed run).
        """
        self.progress = progress_bar(console)
        self.bar = self.progress.add_task("cases", total=total, completed=completed)

    def __enter__(self) -> Callable[[str], None]:
        """Start the bar and return ``advance(label)``, to call after each case."""
        self.progress.start()

        def advance(label: str) -> None:
            self.progress.update(self.bar, advance=1, description=f"done {label}")

        return advance

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        """Stop the bar."""
        self.progress.stop()
