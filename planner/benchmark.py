"""The real-data benchmark: every scene set, every configuration, attempts until success.

Each construction attempt is answered by an oracle that accepts only the manifest's ``truth``;
the planner replans with the failed construction excluded until it succeeds, runs out of
constructions, or reaches the budget of failed attempts. Parsed and grounded tasks, and the
heuristics' precomputation, are shared by every case of a worker process.
"""

from __future__ import annotations

import hashlib
import logging
import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor
from contextlib import AbstractContextManager
from dataclasses import dataclass
from pathlib import Path
from typing import NotRequired, TypedDict

from toolsmith.planner.case_record import CaseAttempt, CaseRecord, configs_of
from toolsmith.planner.errors import PlannerError, ScoreError
from toolsmith.planner.grounding import ground
from toolsmith.planner.heuristics.base import Heuristic
from toolsmith.planner.pddl.parsing import parse_domain, parse_problem
from toolsmith.planner.planning import SearchConfig
from toolsmith.planner.rankings import REAL_RANKINGS, SEARCH_OF_RANKINGS, Ranking, rerank
from toolsmith.planner.replanning import FeatureGuidedPlanner
from toolsmith.planner.scene_sets import SceneSet, check_scene_for_task, check_scene_scores
from toolsmith.planner.score_table import TableScoreSource
from toolsmith.planner.search.space import OperatorGroups
from toolsmith.planner.task import Task
from toolsmith.planner.time_limit import TimeLimit, TimeLimitReached

logger = logging.getLogger(__name__)

PoolFactory = Callable[[int], AbstractContextManager[Executor]]
"""Makes a process pool of the given number of workers, used as a context manager."""

CONFIGS: dict[str, SearchConfig] = {
    "fs+h": SearchConfig("astar", "lmcount", use_phi=True),
    "h": SearchConfig("astar", "lmcount", use_phi=False),
    "fs": SearchConfig("ucs", "blind", use_phi=True),
    "ucs": SearchConfig("ucs", "blind", use_phi=False),
    "wastar+ff": SearchConfig("wastar", "ff", weight=5.0, use_phi=True),
    "ehc+ff": SearchConfig("ehc", "ff", use_phi=True),
    "fs+lmcut": SearchConfig("astar", "lmcut", use_phi=True),
}
"""Benchmark configurations: FS = feature score, H = heuristic (the paper's Table 1 and 2)."""


def config_named(name: str) -> SearchConfig:
    """Return the configuration called ``name``.

    Raises:
        PlannerError: Unknown name (the message lists the known ones).

    """
    if name not in CONFIGS:
        raise PlannerError(f"unknown config {name!r} (known: {', '.join(CONFIGS)})")
    return CONFIGS[name]


def task_files(pddl_root: Path, domain: str, tool: str) -> tuple[Path, Path]:
    """Return ``(domain.pddl, task01.pddl)`` for a domain and tool under ``pddl_root``.

    Raises:
        ScoreError: The folder lacks them (the message lists the domains present).

    """
    domain_file = pddl_root / domain / "domain.pddl"
    problem_file = pddl_root / domain / tool / "task01.pddl"
    if not domain_file.is_file() or not problem_file.is_file():
        present = (
            sorted(p.name for p in pddl_root.iterdir() if p.is_dir()) if pddl_root.is_dir() else []
        )
        raise ScoreError(
            f"{pddl_root}: expected {domain}/domain.pddl and {domain}/{tool}/task01.pddl "
            f"(domains present: {', '.join(present) or 'none'})"
        )
    return domain_file, problem_file


class TaskCache:
    """Parses and grounds each (domain, tool) task once, and shares heuristics between cases.

    Args:
        pddl_root: Folder with ``<domain>/domain.pddl`` and ``<domain>/<tool>/task01.pddl``.
        time_limit_s: Wall-clock limit of each task's parsing and grounding (None: none).
    """

    def __init__(self, pddl_root: Path, time_limit_s: float | None = None) -> None:
        self.pddl_root = pddl_root
        self.time_limit_s = time_limit_s
        self._tasks: dict[tuple[str, str], Task] = {}
        self.groups: dict[tuple[str, str], OperatorGroups] = {}
        self.heuristics: dict[tuple[str, str, str], dict[frozenset[int], Heuristic]] = {}

    def task(self, domain: str, tool: str) -> Task:
        """Return the grounded task for ``domain``/``tool``.

        Raises:
            PlannerError: Its parsing and grounding ran past the time limit (the file and the
                stage named).
        """
        key = (domain, tool)
        if key not in self._tasks:
            domain_file, problem_file = task_files(self.pddl_root, domain, tool)
            limit = TimeLimit(self.time_limit_s)
            try:
                parsed = parse_domain(domain_file, limit)
                self._tasks[key] = ground(parsed, parse_problem(problem_file, parsed, limit),
                                          limit=limit)  # fmt: skip
            except TimeLimitReached as reached:
                why = "--time-limit bounds each task's parsing and grounding, and each search"
                raise PlannerError(f"{problem_file}: {reached} ({why})") from None
            self.groups[key] = OperatorGroups(self._tasks[key])
        return self._tasks[key]


@dataclass(frozen=True)
class BenchmarkOptions:
    """What to run.

    Attributes:
        pddl_root: Folder with ``<domain>/domain.pddl`` and ``<domain>/<tool>/task01.pddl``.
        scores: Score-table folder.
        configs: Configuration names.
        budget: Maximum failed attempts per case, or ``None`` for no cap.
        escalate: Search rejected constructions without trust when the trusted ones run out.
        time_limit_s: Per-search wall-clock limit.

    """

    pddl_root: Path
    scores: Path
    configs: tuple[str, ...]
    budget: int | None = None
    escalate: bool = True
    time_limit_s: float | None = 120.0


def run_case(
    scene: SceneSet,
    config_name: str,
    options: BenchmarkOptions,
    cache: TaskCache,
    scores: TableScoreSource,
) -> CaseRecord:
    """Run one scene set under one configuration until success, exhaustion or the budget.

    Returns:
        The case record of the results JSON.

    """
    ranked = config_name in REAL_RANKINGS
    base = config_named(SEARCH_OF_RANKINGS if ranked else config_name)
    config = SearchConfig(
        base.search, base.heuristic, base.weight, base.use_phi, options.time_limit_s
    )
    task = cache.task(scene.domain, scene.tool)
    shared = cache.heuristics.setdefault((scene.domain, scene.tool, config.heuristic_name), {})
    planner = FeatureGuidedPlanner(
        task,
        config,
        scores if config.use_phi else None,
        scene.binding,
        escalate=options.escalate,
        heuristic_cache=shared,
    )
    if ranked:
        planner.candidates = rerank(planner.candidates, scene_ranking(scene, config_name))
    attempts: list[CaseAttempt] = []
    success, failed, plan_length, status = False, 0, 0, "exhausted"
    while True:
        attempt = planner.next_plan()
        result = attempt.result
        if result.plan is None:
            status = result.status.value
            break
        plan_length = len(result.plan)
        built = attempt.construction
        part, handle = built.pair if built is not None else ("", "")
        seconds = round(result.seconds, 6)
        attempts.append(
            CaseAttempt(part, handle, attempt.trust, attempt.phi, result.expanded, seconds)
        )
        if attempt.op is None or (part, handle) == scene.truth:
            success, status = True, "success"
            break
        failed += 1
        planner.record_failure(attempt.op)
        if options.budget is not None and failed >= options.budget:
            status = "budget"
            break
    return CaseRecord(
        tool=scene.tool,
        domain=scene.domain,
        case=scene.name,
        config=config_name,
        success=success,
        trusted_success=success and bool(attempts) and attempts[-1].trust,
        failed_attempts=failed,
        status=status,
        nodes_expanded=sum(a.nodes_expanded for a in attempts)
        + (0 if success else result.expanded),
        plan_length=plan_length,
        search_seconds=round(
            sum(a.seconds for a in attempts) + (0 if success else result.seconds), 6
        ),
        attempts=tuple(attempts),
    )


def scene_ranking(scene: SceneSet, name: str) -> Ranking:
    """Return a ranking of one scene set, seeded by its name; the oracle knows its truth."""
    seed = int.from_bytes(
        hashlib.blake2b(scene.name.encode("utf-8"), digest_size=4).digest(), "big"
    )
    if name == "oracle":
        return Ranking(name, seed, {(scene.tool, *scene.truth): 1.0})
    return Ranking(name, seed)


def known_config(name: str) -> None:
    """Check a ``bench real`` config name: a search configuration or a ranking.

    Raises:
        PlannerError: Unknown name (the known ones listed).
    """
    if name not in CONFIGS and name not in REAL_RANKINGS:
        known = ", ".join((*CONFIGS, *REAL_RANKINGS))
        raise PlannerError(f"unknown config {name!r} (known: {known})")


def _run_unit(
    scenes: list[SceneSet], config_name: str, options: BenchmarkOptions
) -> list[CaseRecord]:
    """Run the cases of one (domain, tool, config) unit in this process."""
    # The driver's check_benchmark_inputs grounded every task within the limit already: a
    # worker grounds it again unbounded, so a loaded worker does not stop a run under way.
    cache = TaskCache(options.pddl_root)
    scores = TableScoreSource(options.scores)
    return [run_case(s, config_name, options, cache, scores) for s in scenes]


def check_benchmark_inputs(
    scenes: Sequence[SceneSet], options: BenchmarkOptions
) -> tuple[TaskCache, TableScoreSource]:
    """Check every input of a benchmark run before any case starts.

    Args:
        scenes: The cases.
        options: Configurations, budget, paths.

    Returns:
        The grounded tasks (cached) and the score tables, for the cases run in this process.

    Raises:
        PlannerError: An unknown config, a missing task file, a manifest that does not fit its
            task (tool, object count) or names an object the tables lack (file and field named).
    """
    for name in options.configs:
        known_config(name)
    scores = TableScoreSource(options.scores)
    cache = TaskCache(options.pddl_root, options.time_limit_s)
    for scene in scenes:
        task_files(options.pddl_root, scene.domain, scene.tool)
        name = f"the {scene.tool} task ({scene.domain}/{scene.tool}/task01.pddl)"
        check_scene_for_task(scene, cache.task(scene.domain, scene.tool), name)
        check_scene_scores(scene, scores)
    return cache, scores


def run_benchmark(
    scenes: Iterable[SceneSet],
    options: BenchmarkOptions,
    jobs: int = 1,
    progress: Callable[[int, int, list[CaseRecord]], None] | None = None,
    pool: PoolFactory | None = None,
    checked: tuple[TaskCache, TableScoreSource] | None = None,
) -> list[CaseRecord]:
    """Run every scene set under every configuration.

    Args:
        scenes: The cases.
        options: Configurations, budget, paths.
        jobs: Worker processes (1 runs in this process).
        progress: Called as cases finish with (cases done, cases in all, the records that
            just finished), so a caller can save partial results.
        pool: Makes the process pool for ``jobs`` > 1 (given the worker count); the command
            passes ``worlds.worker_pool.worker_pool``, whose workers die with it and stop at
            once on Ctrl-C. Default: a plain ``ProcessPoolExecutor``.
        checked: What :func:`check_benchmark_inputs` returned for these scenes, when the caller
            checked them already (the tasks are then not grounded again); None: check here.

    Returns:
        Case records ordered by configuration, tool and case name.

    """
    scenes = list(scenes)
    # Check the inputs up front, so a bad path or a manifest that does not fit its task fails
    # before any worker starts (the tasks grounded here serve the cases run in this process).
    cache, scores = checked or check_benchmark_inputs(scenes, options)
    units: dict[tuple[str, str, str], list[SceneSet]] = {}
    for config_name in options.configs:
        for scene in scenes:
            units.setdefault((config_name, scene.domain, scene.tool), []).append(scene)
    total = len(scenes) * len(options.configs)
    records: list[CaseRecord] = []
    chunks = [
        (key[0], group[i : i + 4]) for key, group in units.items() for i in range(0, len(group), 4)
    ]
    if jobs <= 1:
        for config_name, chunk in chunks:
            for scene in chunk:
                records.append(run_case(scene, config_name, options, cache, scores))
                if progress:
                    progress(len(records), total, records[-1:])
    else:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        make_pool = pool or ProcessPoolExecutor
        with make_pool(min(jobs, os.cpu_count() or jobs)) as workers:
            futures = [workers.submit(_run_unit, chunk, name, options) for name, chunk in chunks]
            for future in as_completed(futures):
                finished = future.result()
                records.extend(finished)
                if progress:
                    progress(len(records), total, finished)
    order = {name: i for i, name in enumerate(options.configs)}
    records.sort(key=lambda r: (order[r.config], r.tool, r.case))
    return records


Stats = dict[str, float]
"""Aggregates of some cases: cases, successes, trusted successes and the means."""


class BenchmarkSummary(TypedDict):
    """The results file's ``summary``: stats per config, per domain and config, per tool and config.

    ``wall_seconds`` (the whole run's) is added by the command that ran it.
    """

    configs: dict[str, Stats]
    domains: dict[str, dict[str, Stats]]
    tools: dict[str, dict[str, Stats]]
    wall_seconds: NotRequired[float]


def _stats(rows: Sequence[CaseRecord]) -> Stats:
    """Return the aggregates of a non-empty group of cases."""
    n = len(rows)
    return {
        "cases": n,
        "success": sum(r.success for r in rows),
        "trusted_success": sum(r.trusted_success for r in rows),
        "mean_failed_attempts": sum(r.failed_attempts for r in rows) / n,
        "mean_nodes_expanded": sum(r.nodes_expanded for r in rows) / n,
        "mean_search_seconds": sum(r.search_seconds for r in rows) / n,
    }


def summarize(records: Sequence[CaseRecord]) -> BenchmarkSummary:
    """Aggregate case records per configuration, per domain and per tool.

    Returns:
        ``{"configs": {config: stats}, "domains": {domain: {config: stats}},
        "tools": {tool: {config: stats}}}``, where stats hold cases, successes, trusted
        successes, mean failed attempts, mean nodes expanded and mean search seconds.

    """
    configs = configs_of(records)

    def grouped(key: Callable[[CaseRecord], str]) -> dict[str, dict[str, Stats]]:
        out: dict[str, dict[str, Stats]] = {}
        for value in sorted({key(r) for r in records}):
            for config in configs:
                rows = [r for r in records if key(r) == value and r.config == config]
                if rows:
                    out.setdefault(value, {})[config] = _stats(rows)
        return out

    return {
        "configs": {c: _stats([r for r in records if r.config == c]) for c in configs},
        "domains": grouped(lambda r: r.domain),
        "tools": grouped(lambda r: r.tool),
    }


def uses_trust(config: str) -> bool:
    """Whether a config plans with the feature score (so has sensor trust to drop).

    A config this version does not know (a later bench's) counts as one that does.
    """
    return CONFIGS[config].use_phi if config in CONFIGS else True  # a ranking: FS+H's trust
