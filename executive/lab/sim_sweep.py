"""The simulated sweep of ``bench sim``: every suite scene under every config, resumable.

The cases run over a local spawn process pool (``backend="local"``) or as Ray tasks
(``backend="ray"``). The results file is written (atomically) after every finished case with
``complete: false`` until all cases are in; a rerun with the same file skips the (scene, config)
pairs it already holds, after checking that its suite and configs are the ones asked for.
"""

from __future__ import annotations

import json
import multiprocessing
import time
from collections.abc import Generator
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.bench_sim import SuiteListing, SuiteScene, run_case
from toolsmith.executive.lab.json_files import run_header, write_json_atomic
from toolsmith.executive.lab.progress import CaseProgress
from toolsmith.planner.case_record import CaseRecord, CaseRecordError, read_cases

if TYPE_CHECKING:
    from rich.console import Console


@dataclass(frozen=True)
class SimSweep:
    """What one ``bench sim`` runs.

    Attributes:
        listing: The suite's accepted scenes.
        configs: Config names, in the order of the results.
        models: A ``toolsmith train`` folder.
        out: The results file (resumed when it exists).
        budget: Stop a case after this many failed attempts (None: no limit).
        escalate: Drop trust in the sensors after the trusted candidates fail.
        backend: ``local`` (a process pool) or ``ray``.
        jobs: Worker processes, or Ray CPUs.
        per_tool: Only the first N scenes of each tool were listed (None: all), as recorded.
    """

    listing: SuiteListing
    configs: tuple[str, ...]
    models: Path
    out: Path
    budget: int | None
    escalate: bool
    backend: str
    jobs: int
    per_tool: int | None

    def header(self) -> dict[str, Any]:
        """Return the results file's description of the run."""
        return run_header(
            {
                "suite": self.listing.suite,
                "suite_dir": str(self.listing.folder),
                "configs": list(self.configs),
                "budget": self.budget,
                "escalate": self.escalate,
                "backend": self.backend,
                "jobs": self.jobs,
                "per_tool": self.per_tool,
            }
        )


@dataclass(frozen=True)
class SweepStart:
    """A sweep's state before it runs.

    Attributes:
        header: The results file's description of the run.
        done: The cases the results file already holds, keyed by (case, config).
        todo: The (scene, config) pairs still to run.
    """

    header: dict[str, Any]
    done: dict[tuple[str, str], CaseRecord]
    todo: list[tuple[SuiteScene, str]]


def start_sweep(sweep: SimSweep) -> SweepStart:
    """Read what an existing results file holds and return what is left to run.

    Raises:
        ExecutiveError: The results file is unreadable or ran other options.
    """
    header = sweep.header()
    done = resumed(sweep.out, header)
    todo = [(s, c) for c in sweep.configs for s in sweep.listing.scenes if (s.name, c) not in done]
    return SweepStart(header, done, todo)


def run_sweep(sweep: SimSweep, start: SweepStart, console: Console) -> list[CaseRecord]:
    """Run the cases left, saving the results after each one, with a progress bar.

    Args:
        sweep: What to run.
        start: From :func:`start_sweep`.
        console: Where the progress bar is drawn (stderr).

    Returns:
        Every case record, the resumed ones included.
    """
    header, listing, configs = start.header, sweep.listing, sweep.configs
    records = list(start.done.values())
    started = time.perf_counter()
    with CaseProgress(console, len(configs) * len(listing.scenes), len(start.done)) as advance:
        cases = run_all(start.todo, sweep.models, sweep.budget, sweep.jobs, sweep.escalate,
                        sweep.backend)  # fmt: skip
        # Closed at once on an abort, so the workers (or Ray tasks) stop now, not at exit.
        with closing(cases):
            for record in cases:
                records.append(record)
                advance(f"{record.case} {record.config}")
                write_json_atomic(sweep.out, results(header, records, configs, listing, False))
    # The sweep's own wall time (this invocation: a resumed run counts only the cases it ran).
    header["run"] = {"cases": len(start.todo), "seconds": round(time.perf_counter() - started, 1)}
    write_json_atomic(sweep.out, results(header, records, configs, listing, True))
    return records


def resumed(out: Path, header: dict[str, Any]) -> dict[tuple[str, str], CaseRecord]:
    """Return the cases an existing results file already holds, keyed by (case, config).

    Raises:
        ExecutiveError: The file is unreadable, or ran another suite, configs, budget or
            escalation.
    """
    if not out.exists():
        return {}
    try:
        data = json.loads(out.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise ExecutiveError(f"--out: {out}: cannot resume, not a results file: {exc}") from None
    if not isinstance(data, dict) or not isinstance(data.get("cases"), list):
        raise ExecutiveError(f"--out: {out}: cannot resume, expected an object with 'cases'")
    old, new = data.get("options", {}), header["options"]
    for key in ("suite", "configs", "budget", "escalate"):
        if old.get(key) != new[key]:
            raise ExecutiveError(
                f"--out: {out} holds a run with {key} {old.get(key)!r}, not {new[key]!r}; "
                "give another --out or the same options"
            )
    try:
        cases = read_cases(data["cases"], f"--out: {out}")
    except CaseRecordError as exc:
        raise ExecutiveError(f"cannot resume: {exc}") from None
    return {(c.case, c.config): c for c in cases}


def run_all(
    todo: list[tuple[SuiteScene, str]],
    models: Path,
    budget: int | None,
    jobs: int,
    escalate: bool = True,
    backend: str = "local",
) -> Generator[CaseRecord, None, None]:
    """Yield each case's record as it finishes (locally: in this process with one job)."""
    if backend == "ray":
        from toolsmith.executive.lab.ray_backend import run_all_ray

        yield from run_all_ray(todo, models, budget, jobs, escalate)
        return
    if jobs <= 1 or len(todo) <= 1:
        for scene, config in todo:
            yield run_case(scene, config, models, budget, escalate)
        return
    # Spawned, not forked: a forked child would inherit the parent's PyBullet state.
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(jobs, len(todo)), mp_context=context) as pool:
        futures: list[Future[CaseRecord]] = [
            pool.submit(run_case, scene, config, models, budget, escalate) for scene, config in todo
        ]
        for future in as_completed(futures):
            yield future.result()


def results(
    header: dict[str, Any],
    records: list[CaseRecord],
    configs: tuple[str, ...],
    listing: SuiteListing,
    complete: bool,
) -> dict[str, Any]:
    """Return the results document, cases ordered by config then suite order."""
    config_order = {c: i for i, c in enumerate(configs)}
    scene_order = {s.name: i for i, s in enumerate(listing.scenes)}
    cases = sorted(
        records,
        key=lambda r: (config_order[r.config], scene_order.get(r.case, len(scene_order))),
    )
    return {**header, "complete": complete, "cases": [r.to_json() for r in cases]}
