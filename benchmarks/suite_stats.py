"""Summarise a suite folder, finished or still being built: draws, trials, working pairs, causes.

Run from the repository root with the project's virtual environment::

    .venv/bin/python -m benchmarks.suite_stats SUITE_DIR [--out FILE.json]

Reads every ``<scene>.verification.json`` (accepted scenes) and ``<scene>.rejected.json`` (the
draws rejected so far) of the folder, so it also describes a build that is still running. Per
tool: the scenes accepted, the draws they took (accepted scene: the accepted draw's number plus
one), the draws rejected without physics (no pair the rules let attach) and by physics (no pair
worked in 2 of 3 copies), the working pairs per scene, how many working pairs hold a foreign
(test-only) object, the trials run and their outcomes' causes, and the trials' wall seconds.
Prints the table and writes the JSON (default ``benchmarks/results/suite_stats_<folder>.json``).
"""

from __future__ import annotations

import argparse
import statistics
import sys
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from benchmarks.outputs import check_out, write_json
from toolsmith.executive.lab.scene_records import read_rejected, read_verification
from toolsmith.worlds.catalogue import load_catalogue


def _tool(name: str) -> str:
    """``paper-sim-hit-03`` -> ``hit``."""
    return name.rsplit("-", 2)[-2]


def seen_share(folder: Path) -> dict[str, Any]:
    """Return per tool how many (working pair, copy) have both parts segmented by the camera."""
    from toolsmith.perception.segmentation import declared_objects, segment_scene
    from toolsmith.worlds.scenario import load_scenario
    from toolsmith.worlds.world import World

    out: dict[str, Any] = {}
    for check in sorted(folder.glob("*.verification.json")):
        if ".stale." in check.name:
            continue
        verification = read_verification(check).verification
        row = out.setdefault(_tool(verification.scenario), {"pairs_in_copies": 0, "seen": 0})
        for copy_name in verification.copies:
            scenario = load_scenario(folder / copy_name)
            with World.create(scenario) as world:
                frame = world.camera.capture()
            seen = {
                o.name for o in segment_scene(frame, declared_objects(scenario)).scene_objects()
            }
            for pair in verification.working:
                row["pairs_in_copies"] += 1
                row["seen"] += {pair.construction.action_part, pair.construction.handle} <= seen
    return out


def summarise(folder: Path) -> dict[str, Any]:
    """Return per tool what the folder holds."""
    catalogue = load_catalogue()
    tools: dict[str, dict[str, Any]] = {}
    for check in sorted(folder.glob("*.verification.json")):
        if ".stale." in check.name:
            continue
        stored = read_verification(check)
        verification = stored.verification
        row = tools.setdefault(_tool(verification.scenario), _empty())
        row["accepted"] += 1
        row["draws_per_accepted"].append((stored.attempt or 0) + 1)
        working = verification.working
        row["working_pairs"].append(len(working))
        parts = [(p.construction.action_part, p.construction.handle) for p in working]
        row["working_with_foreign"] += sum(
            any(catalogue.spec(n).family != "catalogue" for n in pair) for pair in parts
        )
        for pair in verification.pairs:
            for trial in pair.trials:
                row["trials"] += 1
                row["causes"][trial.cause or "success"] += 1
                row["trial_seconds"] += trial.seconds
    for check in sorted(folder.glob("*.verification.json")):
        if ".stale." in check.name:
            continue
        stored = read_verification(check)
        row = tools[_tool(stored.verification.scenario)]
        for reason in stored.rejections or ():
            row["rejections"][_rejection_kind(reason)] += 1
    for rejected in sorted(folder.glob("*.rejected.json")):
        record = read_rejected(rejected)
        row = tools.setdefault(_tool(record.scenario), _empty())
        row["unfinished"] += 1
        row["unfinished_rejections"] += len(record.rejections)
        for reason in record.rejections:
            row["rejections"][_rejection_kind(reason)] += 1
    return {tool: _finish(row) for tool, row in sorted(tools.items())}


def _rejection_kind(reason: str) -> str:
    """Return why a draw was rejected: no attachable pair, no working pair, or did not build."""
    if "no pair the rules let attach" in reason:
        return "no_attachable_pair"
    if "does not build" in reason:
        return "does_not_build"
    return "no_working_pair"


def _empty() -> dict[str, Any]:
    """A tool's counters."""
    return {"accepted": 0, "draws_per_accepted": [], "working_pairs": [],
            "working_with_foreign": 0, "trials": 0, "causes": Counter(), "trial_seconds": 0.0,
            "rejections": Counter(), "unfinished": 0, "unfinished_rejections": 0}  # fmt: skip


def _finish(row: dict[str, Any]) -> dict[str, Any]:
    """Turn a tool's counters into its summary."""
    draws, working = row.pop("draws_per_accepted"), row.pop("working_pairs")
    row["draws_per_accepted_median"] = statistics.median(draws) if draws else None
    row["draws_per_accepted_max"] = max(draws) if draws else None
    row["working_pairs_mean"] = round(statistics.fmean(working), 2) if working else None
    row["working_pairs_min"] = min(working) if working else None
    row["causes"] = dict(sorted(row["causes"].items()))
    row["rejections"] = dict(sorted(row["rejections"].items()))
    row["trial_seconds"] = round(row["trial_seconds"], 1)
    return row


def main(argv: Sequence[str] | None = None) -> int:
    """Summarise the folder, print it and write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("suite", type=Path, help="a suite folder (built or being built)")
    parser.add_argument(
        "--seen", action="store_true", help="also count the working pairs the camera sees"
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="JSON file (default benchmarks/results/suite_stats_<folder>.json)",
    )
    args = parser.parse_args(argv)
    out = args.out or Path("benchmarks/results") / f"suite_stats_{args.suite.name}.json"
    check_out(parser, out)
    if not args.suite.is_dir():
        parser.error(f"{args.suite}: no such folder (a suite folder, built or being built)")
    if not any(args.suite.glob("*.json")):
        parser.error(f"{args.suite}: no manifest, scene or verification file: not a suite folder")
    stats = summarise(args.suite)
    if args.seen:
        for tool, row in seen_share(args.suite).items():
            stats[tool]["working_pairs_seen"] = row
            print(f"{tool}: both parts seen for {row['seen']} of {row['pairs_in_copies']} "
                  "(working pair, copy)")  # fmt: skip
    for tool, r in stats.items():
        print(f"{tool}: {r['accepted']} accepted (median {r['draws_per_accepted_median']} draws, "
              f"max {r['draws_per_accepted_max']}), working pairs mean {r['working_pairs_mean']} "
              f"min {r['working_pairs_min']}, {r['working_with_foreign']} with a foreign object, "
              f"{r['trials']} trials {r['causes']}, draws rejected {r['rejections']} (a "
              f"build still drawing or given up on {r['unfinished']} scenes)")  # fmt: skip
    write_json(out, {"suite": str(args.suite), "tools": stats})
    return 0


if __name__ == "__main__":
    sys.exit(main())
