"""The simulated sweep of ``bench sim``: every suite scene under every config, resumable.

The cases run over a local spawn process pool (``backend="local"``) or as Ray tasks
(``backend="ray"``). The results file is written (atomically) after every finished case with
``complete: false`` until all cases are in; a rerun with the same file skips the (scene, config)
pairs it already holds, after checking that the file belongs to this run (its identity: the
suite's and the models' content, the options, the code version; its cases valid and in the
suite: :mod:`executive.lab.results_identity`). ``restart`` starts a fresh file instead.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import time
from collections.abc import Generator
from concurrent.futures import Future, as_completed
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from toolsmith.executive.behaviours.base import DEFAULT_ROBUSTNESS, Robustness
from toolsmith.executive.lab.bench_sim import SuiteListing, SuiteScene, run_case
from toolsmith.executive.lab.json_files import run_header, write_json_atomic
from toolsmith.executive.lab.progress import CaseProgress
from toolsmith.executive.lab.results_identity import (
    OptionValue,
    RunIdentity,
    code_version,
    models_input,
    resume_cases,
    suite_input,
)
from toolsmith.executive.lab.sim_metrics import summary
from toolsmith.executive.lab.suite_manifest import MANIFEST_FILE, SuiteManifest
from toolsmith.planner.case_record import CaseRecord
from toolsmith.worlds.suites import COPIES
from toolsmith.worlds.worker_pool import worker_pool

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
        restart: Start a fresh results file, whatever ``out`` holds (replaced at the first save).
        seeds: The perturbed copies each scene runs as.
        memo_from: The suite ``memo`` learned from, or None.
        robustness: The recoveries after execution failures and the told positions' jitter.
        suite_parameters: How the suite's recorded parameters differ from this code's
            (:func:`~executive.lab.frozen_parameters.parameter_differences`; None: none recorded).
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
    restart: bool = False
    seeds: int = COPIES
    memo_from: str | None = None
    robustness: Robustness = DEFAULT_ROBUSTNESS
    suite_parameters: tuple[str, ...] | None = ()

    def identity(self) -> RunIdentity:
        """Return what the results file belongs to.

        Raises:
            ExecutiveError: The suite's or the models' manifest is not JSON.
            FileAccessError: A suite or model file cannot be read.
        """
        manifest = SuiteManifest.read(self.listing.folder / MANIFEST_FILE)
        options: tuple[tuple[str, OptionValue], ...] = (
            ("configs", self.configs),
            ("budget", self.budget),
            ("escalate", self.escalate),
            ("recoveries", self.robustness.recoveries),
            ("prior_jitter_m", self.robustness.prior_jitter_m),
            ("recovery_moves", self.robustness.moves),
            ("per_tool", self.per_tool),
            ("seed", manifest.seed),
            ("seeds", self.seeds),
        )
        inputs = (suite_input(self.listing), models_input(self.models))
        if self.memo_from is not None:
            memo = SuiteManifest.read(Path(self.memo_from) / MANIFEST_FILE)
            options = (*options, ("memo_from", memo.name_or(Path(self.memo_from))),
                       ("memo_table", _memo_digest(self.listing)))  # fmt: skip
        return RunIdentity("bench sim", inputs, options, code_version())

    def header(self, identity: RunIdentity) -> dict[str, Any]:
        """Return the results file's description of the run, with ``identity`` (see above)."""
        return run_header(
            {
                "suite": self.listing.suite,
                "suite_dir": str(self.listing.folder),
                "configs": list(self.configs),
                "budget": self.budget,
                "escalate": self.escalate,
                "recoveries": self.robustness.recoveries,
                "prior_jitter_m": self.robustness.prior_jitter_m,
                "recovery_moves": self.robustness.moves,
                "backend": self.backend,
                "jobs": self.jobs,
                "per_tool": self.per_tool,
                "seeds": self.seeds,
                "memo_from": self.memo_from,
                "suite_parameters": {
                    "recorded": self.suite_parameters is not None,
                    "differences": list(self.suite_parameters or ()),
                },
            },
            identity.to_json(),
        )


def _memo_digest(listing: SuiteListing) -> str:
    """Return the SHA-256 of the memo table the scenes carry (what memo learned)."""
    table = listing.scenes[0].memo if listing.scenes else ()
    return hashlib.sha256(json.dumps([[list(k), v] for k, v in table]).encode()).hexdigest()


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

    Nothing runs and nothing is written before the results file is checked.

    Raises:
        ExecutiveError: The results file is not one, belongs to another run (what differs said)
            or holds a case that fails the schema or is not in the suite; not with ``restart``.
    """
    identity = sweep.identity()
    header = sweep.header(identity)
    done: dict[tuple[str, str], CaseRecord] = {}
    if not sweep.restart:
        pairs = [(s.name, c) for c in sweep.configs for s in sweep.listing.scenes]
        cases = resume_cases(sweep.out, identity, pairs, simulated=True)
        done = {(c.case, c.config): c for c in cases}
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
                        sweep.backend, sweep.robustness)  # fmt: skip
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


def run_all(
    todo: list[tuple[SuiteScene, str]],
    models: Path,
    budget: int | None,
    jobs: int,
    escalate: bool = True,
    backend: str = "local",
    robustness: Robustness = DEFAULT_ROBUSTNESS,
) -> Generator[CaseRecord, None, None]:
    """Yield each case's record as it finishes (locally: in this process with one job)."""
    if backend == "ray":
        from toolsmith.executive.lab.ray_backend import run_all_ray

        yield from run_all_ray(todo, models, budget, jobs, escalate, robustness)
        return
    if jobs <= 1 or len(todo) <= 1:
        for scene, config in todo:
            yield run_case(scene, config, models, budget, escalate, robustness)
        return
    # Spawned, not forked: a forked child would inherit the parent's PyBullet state.
    # Its workers die with this process; an interrupt cancels the rest and kills them at once.
    context = multiprocessing.get_context("spawn")
    with worker_pool(min(jobs, len(todo)), context) as pool:
        futures: list[Future[CaseRecord]] = [
            pool.submit(run_case, scene, config, models, budget, escalate, robustness)
            for scene, config in todo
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
    document = {**header, "complete": complete, "cases": [r.to_json() for r in cases]}
    if complete and cases:
        document["summary"] = summary(cases, configs, header["options"].get("budget"))
    return document
