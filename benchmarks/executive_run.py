"""Benchmark ``toolsmith run``: wall time of whole runs of the default scenario and of each phase.

Run from the repository root with the project's virtual environment::

    .venv/bin/python -m benchmarks.executive_run [--models DIR] [--repeats N] [--out FILE.json]

Two runs of the default scenario (cooking-flip-eggs, ten objects), headless, with the trained
perception models (``--models``, default ``perception/models``; when that folder has no models,
the ``fast`` ones are trained into a temporary folder first and the results say so):

- ``as_planned``: the executive alone: perceive, score, plan, build, use.
- ``one_failed_attempt``: a scripted operator edits the first proposal to tongs gripping the
  yellow foam block, which the arm cannot build; the executive repairs (release, home), replans
  without that pair and builds its own next choice. This is the run the issue's target is for:
  under 60 s of wall time with one failed attempt on this 2-core machine.

For each run: success, attempts and outcomes, nodes expanded, simulated time, the run's wall
time (world built to summary), the process's wall time including imports and loading the
models, and the wall time of each phase (perceive, score, plan, join, use, replan). The physics
is deterministic, so repeats differ only in wall time; the median is reported.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from benchmarks.outputs import check_out, write_json

STARTED = time.perf_counter()

from toolsmith.executive.behaviours.base import ExecutiveSettings  # noqa: E402
from toolsmith.executive.live_scores import load_components  # noqa: E402
from toolsmith.executive.operator import AutoApprove, Operator, ScriptedOperator  # noqa: E402
from toolsmith.executive.runner import RunResult, run_scenario  # noqa: E402
from toolsmith.executive.trace import NullTrace  # noqa: E402
from toolsmith.perception.model_folder import has_models  # noqa: E402
from toolsmith.worlds.scenario import DEFAULT_SCENARIO  # noqa: E402

REPO = Path(__file__).resolve().parent.parent

IMPORT_S = time.perf_counter() - STARTED
WALL_TARGET_S = 60.0
DEFAULT_MODELS = REPO / "perception" / "models"
DEFAULT_OUT = REPO / "benchmarks" / "results" / "run.json"
PHASES = ("perceive", "score", "plan", "join", "use", "replan")
FAILING_EDIT = "edit yellow_foam tongs"


def _models(folder: Path) -> tuple[Path, str]:
    """The models folder to use and where it came from (trained fast ones if it is empty)."""
    if has_models(folder):
        return folder, str(folder)
    from toolsmith.perception.training import train_perception

    out = Path(tempfile.mkdtemp(prefix="toolsmith-models-"))
    train_perception(out, "fast", seed=0)
    return out, f"fast models trained for this benchmark ({folder} has none)"


def _once(models: Path, operator: Operator) -> dict[str, Any]:
    """One run of the default scenario, timed."""
    start = time.perf_counter()
    components = load_components(models)
    loaded = time.perf_counter() - start
    result: RunResult = run_scenario(
        DEFAULT_SCENARIO,
        components,
        ExecutiveSettings(budget=5),
        operator=operator,
        trace=NullTrace(),
        handle_interrupts=False,
    )
    return {
        "success": result.success,
        "outcome": result.outcome,
        "reason": result.reason,
        "attempts": [
            {
                "action_part": a.construction.action_part,
                "handle": a.construction.handle,
                "outcome": a.outcome.value,
            }
            for a in result.attempts
        ],
        "failed_attempts": result.failed_attempts,
        "nodes_expanded": result.nodes_expanded,
        "ticks": result.ticks,
        "sim_s": round(result.sim_s, 3),
        "run_wall_s": round(result.wall_s, 3),
        "load_models_s": round(loaded, 3),
        "phases_wall_s": {p: round(result.phases.get(p, 0.0), 3) for p in PHASES},
    }


def _median(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """The first run's outcome with the median of every wall time over the repeats."""
    merged = dict(runs[0])
    merged["run_wall_s"] = round(statistics.median(r["run_wall_s"] for r in runs), 3)
    merged["phases_wall_s"] = {
        p: round(statistics.median(r["phases_wall_s"][p] for r in runs), 3) for p in PHASES
    }
    merged["process_wall_s"] = round(IMPORT_S + merged["load_models_s"] + merged["run_wall_s"], 3)
    merged["repeats"] = len(runs)
    return merged


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and write the results file."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", type=Path, default=DEFAULT_MODELS)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    check_out(parser, args.out)
    models, source = _models(args.models)
    operators: dict[str, Callable[[], Operator]] = {
        "as_planned": lambda: AutoApprove(),
        "one_failed_attempt": lambda: ScriptedOperator.from_text(FAILING_EDIT),
    }
    runs = {}
    for name, make in operators.items():
        runs[name] = _median([_once(models, make()) for _ in range(args.repeats)])
        print(f"{name}: {json.dumps(runs[name])}")
    failed = runs["one_failed_attempt"]
    results = {
        "benchmark": "toolsmith run on the default scenario",
        "scenario": DEFAULT_SCENARIO,
        "models": source,
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
        "import_s": round(IMPORT_S, 3),
        "wall_target_s": WALL_TARGET_S,
        "target_met": failed["failed_attempts"] == 1 and failed["process_wall_s"] < WALL_TARGET_S,
        "runs": runs,
    }
    write_json(args.out, results, indent=2)
    print(f"wrote {args.out}; target met: {results['target_met']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
