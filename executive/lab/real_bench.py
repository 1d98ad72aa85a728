"""The real-data benchmark of ``bench real``, with a progress bar and partial results saved.

After every finished case the finished cases are written with ``complete: false`` (atomically),
so an interrupted or killed run keeps them and a stop before the first case leaves the previous
file as it was (``--restart`` replaces it only then); at the end the file holds
every case and the summary, ``complete: true``. A rerun with the same file resumes: it runs only
the (scene set, config) cases the file lacks, after checking that the file belongs to this run
(:func:`real_resumed`); ``--restart`` starts afresh.
"""

from __future__ import annotations

import dataclasses
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from toolsmith.executive.lab.json_files import run_header, write_json_atomic
from toolsmith.executive.lab.progress import progress_bar
from toolsmith.executive.lab.results_identity import (
    OptionValue,
    RunIdentity,
    code_version,
    resume_cases,
    scene_set_inputs,
)
from toolsmith.planner.benchmark import (
    BenchmarkOptions,
    BenchmarkSummary,
    check_benchmark_inputs,
    run_benchmark,
    summarize,
)
from toolsmith.worlds.worker_pool import worker_pool

if TYPE_CHECKING:
    from rich.console import Console

    from toolsmith.planner.case_record import CaseRecord
    from toolsmith.planner.scene_sets import SceneSet


def real_identity(scenes: Sequence[SceneSet], options: BenchmarkOptions, sets: Path) -> RunIdentity:
    """Return what a ``bench real`` results file belongs to.

    The scene-set manifests, PDDL task files and score tables by content; the configs, budget,
    escalation and search time limit; the code version.

    Raises:
        PlannerError: A task file or score table is missing or malformed.
        FileAccessError: A file cannot be read.
    """
    settings: tuple[tuple[str, OptionValue], ...] = (
        ("configs", options.configs),
        ("budget", options.budget),
        ("escalate", options.escalate),
        ("time_limit_s", options.time_limit_s),
    )
    inputs = scene_set_inputs(scenes, options, sets)
    return RunIdentity("bench real", inputs, settings, code_version())


def real_resumed(
    out: Path, identity: RunIdentity, scenes: Sequence[SceneSet], configs: Sequence[str]
) -> tuple[CaseRecord, ...]:
    """Return the cases a results file already holds for this run (none: no file).

    Raises:
        ExecutiveError: The file is not a results file, belongs to another run (what differs
            said), or holds a case that fails the schema or is not in the run.
    """
    pairs = [(s.name, c) for c in configs for s in scenes]
    return resume_cases(out, identity, pairs, simulated=False)


def real_header(
    options: BenchmarkOptions,
    folders: tuple[str, str, str],
    budget: int | None,
    jobs: int,
    identity: RunIdentity | None = None,
) -> dict[str, Any]:
    """Return the results file's description of a ``bench real`` run.

    Args:
        options: The benchmark's options.
        folders: The scene-set, PDDL and score folders, as given.
        budget: ``--budget`` as given.
        jobs: Worker processes.
        identity: What the file belongs to (:func:`real_identity`).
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
        },
        identity.to_json() if identity is not None else None,
    )


def run_real_benchmark(
    scenes: Sequence[SceneSet],
    options: BenchmarkOptions,
    jobs: int,
    out: Path,
    header: dict[str, Any],
    console: Console,
    done: Sequence[CaseRecord] = (),
) -> tuple[list[CaseRecord], BenchmarkSummary]:
    """Run every scene set under every config, saving partial results, and write the results.

    Args:
        scenes: The cases.
        options: Configurations, budget, paths.
        jobs: Worker processes.
        out: The results file.
        header: From :func:`real_header`.
        console: Where the progress bar is drawn (stderr).
        done: The cases a resumed file holds (from :func:`real_resumed`): not run again.

    Returns:
        The case records, the resumed ones included, and their summary (with ``wall_seconds``
        of this run).

    Raises:
        PlannerError: Bad inputs.
    """
    started = time.perf_counter()
    checked = check_benchmark_inputs(scenes, options)  # bad inputs fail before the progress bar
    total = len(scenes) * len(options.configs)
    partial: list[CaseRecord] = list(done)
    records: list[CaseRecord] = list(done)

    def finished(_done: int, _total: int, new: list[CaseRecord]) -> None:
        # Saved after every finished case: an interrupted or killed run keeps them all.
        partial.extend(new)
        progress.update(bar, completed=len(partial))
        if len(partial) < total:
            write_json_atomic(out, {**header, "complete": False, "cases": _json(partial)})

    with progress_bar(console) as progress:
        bar = progress.add_task("cases", total=total, completed=len(done))
        for configs, group in remaining(scenes, options.configs, done):
            part = dataclasses.replace(options, configs=configs)
            records += run_benchmark(group, part, jobs, finished, worker_pool, checked)
    order = {name: i for i, name in enumerate(options.configs)}
    records.sort(key=lambda r: (order[r.config], r.tool, r.case))
    summary = summarize(records)
    summary["wall_seconds"] = round(time.perf_counter() - started, 3)
    write_json_atomic(
        out, {**header, "complete": True, "cases": _json(records), "summary": summary}
    )
    return records, summary


def _json(records: Sequence[CaseRecord]) -> list[dict[str, Any]]:
    """Return the records as the results file stores them."""
    return [r.to_json() for r in records]


def remaining(
    scenes: Sequence[SceneSet], configs: Sequence[str], done: Sequence[CaseRecord]
) -> list[tuple[tuple[str, ...], list[SceneSet]]]:
    """Return the cases still to run: the scene sets grouped by the configs each lacks.

    A fresh run is one group (every config, every set), so it runs as it always did.
    """
    left = Counter((c.case, c.config) for c in done)
    groups: dict[tuple[str, ...], list[SceneSet]] = {}
    for scene in scenes:
        todo = []
        for config in configs:
            if left[(scene.name, config)] > 0:
                left[(scene.name, config)] -= 1
            else:
                todo.append(config)
        if todo:
            groups.setdefault(tuple(todo), []).append(scene)
    return list(groups.items())
