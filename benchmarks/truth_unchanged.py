"""Whether this code's physics still gives the shipped suites' stored trials, number for number.

Run from the repository root with the project's virtual environment::

    .venv/bin/python -m benchmarks.truth_unchanged [--suites paper-sim adapt-sim] [--jobs 2]
        [--out benchmarks/results/truth_unchanged.json]

A change to a skill's source makes the shipped suites' recorded parameters differ from the
code's (``tests/executive/lab/test_shipped_suites.py``): their truth must be verified again, or
the change shown to change no trial. This runs the evidence for the second: in every accepted
scene of each suite, the stored trials of every working pair and of the two failing pairs that
came nearest to working (among those that ran physics), in the copy numbered the scene's index
modulo the copies, are run again (``verify_pair``, the suite verification's own trial, which
aims at the true bodies) and compared with the stored trial: the outcome and every measured
quantity, exactly and within :data:`RELATIVE_SAME` (floating-point order aside). Wall-clock
seconds are left out. Writes the comparison to ``--out``; exits 1 when any trial is not the
same (an outcome, a quantity missing, or one beyond the tolerance).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from benchmarks.outputs import check_out, write_json

COMMAND = "python -m benchmarks.truth_unchanged"
"""How the results file names this benchmark's command."""

NEAREST_FAILING = 2
"""Failing pairs re-run per scene: the ones whose success rate came nearest to working."""

RELATIVE_SAME = 1e-6
"""Measured values this close (relative) are the same physics, their last digits aside."""


def _trials(folder: Path) -> list[dict[str, Any]]:
    """The stored trials to run again in one suite folder, as picklable rows."""
    from toolsmith.executive.lab.scene_records import read_verification
    from toolsmith.executive.lab.suite_manifest import SuiteManifest

    manifest = SuiteManifest.read(folder / "manifest.json")
    rows = []
    for index, (_, entry) in enumerate(manifest.accepted_scenes()):
        stored = read_verification(folder / str(entry.verification)).verification
        files = [folder / c for c in stored.copies] or [folder / str(entry.file)]
        copy = index % len(files)
        working = [p for p in stored.pairs if p.works]
        ran = [p for p in stored.pairs if not p.works and p.trials[copy].sim_seconds > 0]
        failing = sorted(ran, key=lambda p: -p.success_rate)[:NEAREST_FAILING]
        for pair in (*working, *failing):
            trial = pair.trials[copy]
            rows.append({
                "scene": str(entry.scenario),
                "file": str(files[trial.copy]),
                "action_part": trial.action_part,
                "handle": trial.handle,
                "tool": trial.tool,
                "copy": trial.copy,
                "outcome": str(trial.outcome),
                "measured": dict(trial.measured),
            })  # fmt: skip
    return rows


def _run_again(row: dict[str, Any]) -> dict[str, Any]:
    """Run one stored trial again; return the row with what differs (empty: identical)."""
    from toolsmith.executive.lab.scene_verification import verify_pair

    now = verify_pair(row["file"], row["action_part"], row["handle"], row["tool"], 0.0, row["copy"])
    differs: dict[str, Any] = {}
    if str(now.outcome) != row["outcome"]:
        differs["outcome"] = [row["outcome"], str(now.outcome)]
    for key in sorted(set(row["measured"]) | set(now.measured)):
        held, found = row["measured"].get(key), now.measured.get(key)
        if held != found:
            differs[key] = [held, found]
    relative = [
        abs(held - found) / max(abs(held), abs(found), 1e-12)
        for key, (held, found) in differs.items()
        if key != "outcome" and held is not None and found is not None
    ]
    same = "outcome" not in differs and all(
        held is not None and found is not None for held, found in differs.values()
    )
    worst = max(relative, default=0.0)
    return {
        **{k: v for k, v in row.items() if k != "measured"},
        "differs": differs,
        "largest_relative_difference": worst,
        "same": same and worst <= RELATIVE_SAME,
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Run the stored trials again and write the comparison; 1 when any differs."""
    from toolsmith.executive.lab.frozen_parameters import code_version
    from toolsmith.worlds.scenario import DATA

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--suites", nargs="+", default=["paper-sim", "adapt-sim"])
    parser.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/truth_unchanged.json"))
    args = parser.parse_args(argv)
    check_out(parser, args.out)
    started = time.monotonic()
    suites = []
    for name in args.suites:
        rows = _trials(DATA / "suites" / name)
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            done = []
            for i, result in enumerate(pool.map(_run_again, rows), start=1):
                done.append(result)
                if i % 20 == 0 or i == len(rows):
                    print(f"{name}: {i}/{len(rows)} trials run again", flush=True)
        differing = [r for r in done if r["differs"]]
        suites.append({
            "suite": name,
            "compared": len(done),
            "identical": len(done) - len(differing),
            "same": sum(r["same"] for r in done),
            "outcomes_equal": sum("outcome" not in r["differs"] for r in done),
            "differing": differing,
            "scenes": len({r["scene"] for r in done}),
        })  # fmt: skip
        same = sum(r["same"] for r in done)
        print(f"{name}: {len(done) - len(differing)}/{len(done)} identical, {same} the same "
              f"within {RELATIVE_SAME:g} relative", flush=True)  # fmt: skip
    write_json(args.out, {
        "command": " ".join([COMMAND, *(sys.argv[1:] if argv is None else argv)]),
        "commit": code_version().commit,
        "all_identical": all(not s["differing"] for s in suites),
        "all_same": all(s["same"] == s["compared"] for s in suites),
        "relative_same": RELATIVE_SAME,
        "seconds": round(time.monotonic() - started, 1),
        "suites": suites,
    })  # fmt: skip
    return 0 if all(s["same"] == s["compared"] for s in suites) else 1


if __name__ == "__main__":
    raise SystemExit(main())
