"""The real-data benchmark of ``bench real``, with a progress bar and partial results saved.

Every few seconds, and when Ctrl-C or a stop signal interrupts the run, the finished cases are
written with ``complete: false``, so an interrupted run keeps them; at the end the file holds
every case and the summary, ``complete: true``.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from toolsmith.executive.lab.json_files import run_header, write_json_atomic
from toolsmith.executive.lab.progress import progress_bar
from toolsmith.planner.benchmark import BenchmarkOptions, BenchmarkSummary, run_benchmark, summarize
from toolsmith.worlds.worker_pool import worker_pool

if TYPE_CHECKING:
    from rich.console import Console

    from toolsmith.planner.case_record import CaseRecord
    from toolsmith.planner.scene_sets import SceneSet

SAVE_EVERY_S = 5.0
"""Seconds between two saves of the partial results."""


def real_header(
    options: BenchmarkOptions, folders: tuple[str, str, str], budget: int | None, jobs: int
) -> dict[str, Any]:
    """Return the results file's description of a ``bench real`` run.

    Args:
        options: The benchmark's options.
        folders: The scene-set, PDDL and score folders, as given.
        budget: ``--budget`` as given.
        jobs: Worker processes.
    """
    sets, pddl, scores = folders
    return run_header(
        {
            "sets": str(sets),
            "pddl": str(pddl),
            "scores": str(scores),
            "configs": list(options.configs),
            "budget": budget,
            "escalate": options.escalate,
            "jobs": jobs,
        }
    )


def run_real_benchmark(
    scenes: Sequence[SceneSet],
    options: BenchmarkOptions,
    jobs: int,
    out: Path,
    header: dict[str, Any],
    console: Console,
) -> tuple[list[CaseRecord], BenchmarkSummary]:
    """Run every scene set under every config, saving partial results, and write the results.

    Args:
        scenes: The cases.
        options: Configurations, budget, paths.
        jobs: Worker processes.
        out: The results file.
        header: From :func:`real_header`.
        console: Where the progress bar is drawn (stderr).

    Returns:
        The case records and their summary (with ``wall_seconds``).

    Raises:
        PlannerError: Bad inputs.
    """
    started = time.perf_counter()
    partial: list[CaseRecord] = []
    saved = [time.perf_counter()]
    with progress_bar(console) as progress:
        bar = progress.add_task("cases", total=len(scenes) * len(options.configs))

        def finished(done: int, total: int, records: list[CaseRecord]) -> None:
            progress.update(bar, completed=done)
            partial.extend(records)
            # Save what is done every few seconds: an interrupted run keeps its finished cases.
            if time.perf_counter() - saved[0] > SAVE_EVERY_S and done < total:
                save_partial()

        def save_partial() -> None:
            cases = [r.to_json() for r in partial]
            write_json_atomic(out, {**header, "complete": False, "cases": cases})
            saved[0] = time.perf_counter()

        try:
            records = run_benchmark(scenes, options, jobs, finished, worker_pool)
        except KeyboardInterrupt:
            save_partial()  # Ctrl-C or a stop signal: keep every case finished so far
            raise
    summary = summarize(records)
    summary["wall_seconds"] = round(time.perf_counter() - started, 3)
    cases = [r.to_json() for r in records]
    write_json_atomic(out, {**header, "complete": True, "cases": cases, "summary": summary})
    return records, summary
