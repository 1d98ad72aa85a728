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
quantity, exactly. Wall-clock seconds are left out. Writes the comparison to ``--out`` and
exits 1 when any trial differs.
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

NEAREST_FAILING = 2
"""Failing pairs re-run per scene: the ones whose success rate came nearest to working."""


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
    return {**{k: v for k, v in row.items() if k != "measured"}, "differs": differs}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the stored trials again and write the comparison; 1 when any differs."""
    from toolsmith.executive.lab.frozen_parameters import code_version
    from toolsmith.worlds.scenario import DATA

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--suites", nargs="+", default=["paper-sim", "adapt-sim"])
    parser.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/truth_unchanged.json"))
    args = parser.parse_args(argv)
    check_out(args.out)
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
            "differing": differing,
            "scenes": len({r["scene"] for r in done}),
        })  # fmt: skip
        print(f"{name}: {len(done) - len(differing)}/{len(done)} identical", flush=True)
    write_json(args.out, {
        "command": " ".join(["python -m benchmarks.truth_unchanged", *(sys.argv[1:] if argv is None else argv)]),
        "commit": code_version().commit,
        "all_identical": all(not s["differing"] for s in suites),
        "seconds": round(time.monotonic() - started, 1),
        "suites": suites,
    })  # fmt: skip
    return 0 if all(not s["differing"] for s in suites) else 1


if __name__ == "__main__":
    raise SystemExit(main())
