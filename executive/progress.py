"""The progress bar of the long commands: suite build, suite faults and bench sim.

Done of total and the time left, on a rich console (stderr).
"""

from __future__ import annotations

from typing import Any


def progress_bar(console: Any) -> Any:
    """Return a ``rich.progress.Progress`` with a description, a bar, N/M done and time left."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    columns = ("[progress.description]{task.description}", BarColumn(), MofNCompleteColumn(),
               TimeRemainingColumn())  # fmt: skip
    return Progress(*columns, console=console, transient=False)
