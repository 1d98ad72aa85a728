"""``toolsmith bench sim``: every suite scene under every config, in parallel, resumable.

The cases run over a local spawn process pool (``--backend local``) or as Ray tasks
(``--backend ray``: the cluster at ``RAY_ADDRESS``, else a local Ray with ``--jobs`` CPUs).

The results file is written (atomically) after every finished case with ``complete: false``
until all cases are in; a rerun with the same ``--out`` skips the (scene, config) pairs it
already holds, after checking that its suite and configs are the ones asked for.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import platform
import sys
import time
from collections.abc import Iterator
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from toolsmith.executive.cli.options import config_names
from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.bench_sim import (
    SuiteListing,
    SuiteScene,
    first_per_tool,
    list_scenes,
    run_case,
)
from toolsmith.executive.lab.json_files import write_json_atomic
from toolsmith.executive.lab.progress import progress_bar
from toolsmith.planner.case_record import CaseRecord, CaseRecordError, read_cases

BACKENDS = ("local", "ray")
"""Accepted ``--backend`` values: ``local`` (a process pool, the default) or ``ray`` (Ray tasks)."""


RAY_MISSING = (
    "--backend ray needs ray, an optional extra: pip install 'toolsmith[ray]' "
    "(or use --backend local)"
)
"""The one line for ``--backend ray`` without ray installed."""


def check_backend(backend: str) -> None:
    """Fail early on an unknown backend, or on ``ray`` when ray is not installed.

    Raises:
        ExecutiveError: The backend is unknown, or ray cannot be imported (how to install it said).
    """
    if backend not in BACKENDS:
        raise ExecutiveError(f"unknown --backend {backend!r} (known: {', '.join(BACKENDS)})")
    if backend == "ray":
        try:
            import ray  # noqa: F401  (only whether it imports)
        except ImportError:
            raise ExecutiveError(RAY_MISSING) from None


def run_bench_sim(args: argparse.Namespace) -> int:
    """Run the simulated benchmark and write the results JSON.

    Returns:
        0 when every case ran (whatever its outcome).

    Raises:
        ExecutiveError, PlannerError, PerceptionError: Bad input (the CLI exits 2).
    """
    from rich.console import Console

    from toolsmith.executive.live_scores import load_components
    from toolsmith.perception.model_folder import DEFAULT_MODELS_DIR

    check_backend(args.backend)
    if args.jobs < 1:
        raise ExecutiveError(f"--jobs must be >= 1, got {args.jobs}")
    if args.budget is not None and args.budget < 1:
        raise ExecutiveError(f"--budget must be >= 1, got {args.budget}")
    configs = config_names(args.config)
    listing = list_scenes(Path(args.suite))
    if args.per_tool is not None:
        if args.per_tool < 1:
            raise ExecutiveError(f"--per-tool must be >= 1, got {args.per_tool}")
        listing = first_per_tool(listing, args.per_tool)
    models = Path(args.models) if args.models else DEFAULT_MODELS_DIR
    load_components(models)  # fail on missing models before any worker starts
    out = Path(args.out)
    header = _header(args, listing, configs)
    done = _resumed(out, header)
    todo = [(s, c) for c in configs for s in listing.scenes if (s.name, c) not in done]
    err = Console(stderr=True)
    if done:
        err.print(f"resuming {out}: {len(done)} cases done, {len(todo)} to run")
    records = list(done.values())
    started = time.perf_counter()
    with CaseProgress(err, len(configs) * len(listing.scenes), len(done)) as advance:
        cases = _run_all(todo, models, args.budget, args.jobs, not args.no_escalate, args.backend)
        for record in cases:
            records.append(record)
            advance(f"{record.case} {record.config}")
            write_json_atomic(out, _results(header, records, configs, listing, False))
    # The sweep's own wall time (this invocation: a resumed run counts only the cases it ran).
    header["run"] = {"cases": len(todo), "seconds": round(time.perf_counter() - started, 1)}
    write_json_atomic(out, _results(header, records, configs, listing, True))
    _print_summary(records, configs)
    err.print(f"wrote {out} ({len(records)} cases, {time.perf_counter() - started:.1f} s)")
    return 0


def _header(
    args: argparse.Namespace, listing: SuiteListing, configs: tuple[str, ...]
) -> dict[str, Any]:
    """Return the results file's description of the run."""
    return {
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "command": "toolsmith " + " ".join(sys.argv[1:]),
        "machine": {"python": platform.python_version(), "platform": platform.platform()},
        "options": {
            "suite": listing.suite,
            "suite_dir": str(listing.folder),
            "configs": list(configs),
            "budget": args.budget,
            "escalate": not args.no_escalate,
            "backend": args.backend,
            "jobs": args.jobs,
            "per_tool": args.per_tool,
        },
    }


def _resumed(out: Path, header: dict[str, Any]) -> dict[tuple[str, str], CaseRecord]:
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


def _run_all(
    todo: list[tuple[SuiteScene, str]],
    models: Path,
    budget: int | None,
    jobs: int,
    escalate: bool = True,
    backend: str = "local",
) -> Iterator[CaseRecord]:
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


class CaseProgress:
    """A rich progress bar with the time left; ``advance(label)`` after each case."""

    def __init__(self, console: Any, total: int, completed: int) -> None:
        self.progress = progress_bar(console)
        self.bar = self.progress.add_task("cases", total=total, completed=completed)

    def __enter__(self) -> Any:
        self.progress.start()

        def advance(label: str) -> None:
            self.progress.update(self.bar, advance=1, description=f"done {label}")

        return advance

    def __exit__(self, *exc: object) -> None:
        self.progress.stop()


def _results(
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


def summary_rows(records: list[CaseRecord], configs: tuple[str, ...]) -> list[list[str]]:
    """Return per config: name, successes/cases, mean failed attempts, mean nodes, mean sim s."""
    rows = []
    for name in configs:
        group = [r for r in records if r.config == name]
        if not group:
            continue
        n = len(group)
        rows.append(
            [
                name,
                f"{sum(r.success for r in group)}/{n}",
                f"{sum(r.failed_attempts for r in group) / n:.2f}",
                f"{sum(r.nodes_expanded for r in group) / n:.0f}",
                f"{sum(r.wall_s or 0.0 for r in group) / n:.1f}",
                f"{sum(r.sim_s or 0.0 for r in group) / n:.1f}",
            ]
        )
    return rows


def _print_summary(records: list[CaseRecord], configs: tuple[str, ...]) -> None:
    """Print the summary table to stdout, within the terminal's width."""
    from toolsmith.executive.cli.tables import TableData, print_table, stdout_console

    table = TableData(
        "bench sim: per config (means per case)",
        ("config", "success", "failed attempts", "nodes", "wall s", "sim s"),
    )
    for row in summary_rows(records, configs):
        table.add_row(*row)
    print_table(stdout_console(), table)
