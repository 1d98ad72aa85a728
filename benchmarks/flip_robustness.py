"""Benchmark how robust the designated flips of a suite are to where the egg lies in the pan.

Run from the repository root with the project's virtual environment::

    .venv/bin/python -m benchmarks.flip_robustness [--suite worlds/data/suites/retired/paper-sim]
        [--tries 6] [--radius-m 0.03] [--seed 0] [--jobs 2]
        [--out benchmarks/results/flip_robustness.json]

A failed attempt before the designated one can leave the egg off the pan's centre, where
suite verification never tried the flip. For every flip scene of the suite the designated pair
is joined and used ``--tries`` times in fresh DIRECT worlds, each with the egg moved first to
a point drawn uniformly from the disc of ``--radius-m`` about where it lay (and turned about
its axis), then left to settle for 0.25 s. Each try records whether the flip worked, the
use's reason and the egg's height above the pan's bottom when the turn began (about 0.07 m:
on the lifted blade; about 0.05 m: on edge against the wall; about 0.01 m: still on the floor).
The draws come from ``--seed``, so two runs on the same code give the same results.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from benchmarks.outputs import check_out, write_json
from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.suite_manifest import read_suite_folder
from toolsmith.planner.construction import Outcome
from toolsmith.worlds.scenario import load_scenario
from toolsmith.worlds.worker_pool import worker_pool

# isort: split
# After the project's packages, which pin the BLAS kernels first (worlds.numerics).
import numpy as np

REPO = Path(__file__).resolve().parent.parent

DEFAULT_SUITE = REPO / "worlds" / "data" / "suites" / "retired" / "paper-sim"
"""The retired fixed-pair paper-sim, whose scenes each have one designated flip (the stored
results were measured on it)."""
DEFAULT_OUT = REPO / "benchmarks" / "results" / "flip_robustness.json"
SETTLE_STEPS = 60
"""Steps (0.25 s) the moved egg is left to settle before the join."""


def flip_try(scene_file: str, dx: float, dy: float, yaw: float, pair: str = "") -> dict[str, Any]:
    """Join and use the designated pair of ``scene_file`` with the egg moved by (dx, dy) m.

    Args:
        scene_file: The scene's scenario JSON.
        dx: Shift of the egg along world x, m.
        dy: Shift of the egg along world y, m.
        yaw: The egg's new turn about its axis, rad.
        pair: ``"part,handle"``, the scene's best working flip pair; default its designated one
            (a retired suite's scene).

    Returns:
        The try: scene, shift, outcome, reason and the egg's height when the turn began.
    """
    import pybullet as p

    from toolsmith.manipulation.skills import base as skill_base
    from toolsmith.manipulation.skills.context import SkillContext
    from toolsmith.manipulation.skills.join import JoinSkill
    from toolsmith.manipulation.skills.results import run_skill
    from toolsmith.manipulation.skills.use import UseSkill
    from toolsmith.worlds.props.pan import PanProp
    from toolsmith.worlds.world import World

    scenario = load_scenario(Path(scene_file))
    if pair:
        part, handle = pair.split(",")
    else:
        assert scenario.truth is not None
        part, handle = scenario.truth.action_part, scenario.truth.handle
    heights: dict[str, float] = {}
    with World.create(scenario) as world:
        ctx = SkillContext.from_world(world)
        pan = next(prop for prop in world.props if isinstance(prop, PanProp))
        cid = world.client_id
        x, y, z = p.getBasePositionAndOrientation(pan.pancake_id, physicsClientId=cid)[0]
        turned = p.getQuaternionFromEuler((0.0, 0.0, yaw))
        p.resetBasePositionAndOrientation(
            pan.pancake_id, (x + dx, y + dy, z), turned, physicsClientId=cid
        )
        world.step(SETTLE_STEPS)
        phase = skill_base.SkillBase.phase

        def watched(skill: skill_base.SkillBase, description: str) -> None:
            if description == "turning the egg over":
                egg_z = pan.target_position()[2] - pan.pose.position[2]
                heights["egg_z_at_turn_m"] = round(egg_z, 4)
            phase(skill, description)

        skill_base.SkillBase.phase = watched  # type: ignore[method-assign, assignment]
        try:
            joined = run_skill(JoinSkill(ctx, part, handle))
            used = run_skill(UseSkill(ctx, None, scenario.task.tool)) if joined.success else None
        finally:
            skill_base.SkillBase.phase = phase  # type: ignore[method-assign]
    if used is None:
        outcome, reason = Outcome.ATTACH_FAILED, joined.reason
    else:
        outcome = Outcome.SUCCESS if used.success else Outcome.USE_FAILED
        reason = used.reason
    return {
        "scene": scenario.name,
        "shift_m": [round(dx, 5), round(dy, 5)],
        "distance_m": round(math.hypot(dx, dy), 5),
        "outcome": outcome.value,
        "reason": reason,
        "egg_z_at_turn_m": heights.get("egg_z_at_turn_m"),
    }


def draws(
    scenes: Sequence[tuple[Path, str]], tries: int, radius_m: float, seed: int
) -> list[tuple[str, float, float, float, str]]:
    """The (scene, dx, dy, yaw, pair) of every try, uniform over the disc of ``radius_m``."""
    rng = np.random.default_rng(seed)
    jobs = []
    for scene, pair in scenes:
        for _ in range(tries):
            r = radius_m * math.sqrt(float(rng.random()))
            a = 2.0 * math.pi * float(rng.random())
            yaw = 2.0 * math.pi * float(rng.random())
            jobs.append((str(scene), r * math.cos(a), r * math.sin(a), yaw, pair))
    return jobs


def flip_scenes(suite: Path) -> list[tuple[Path, str]]:
    """The accepted flip scenes of ``suite`` and the pair to flip with, in manifest order.

    A scene of a built suite flips with its best working flip pair in its first copy (the copy
    its truth was decided in); a retired suite's scene with its designated pair ("").
    """
    _, entries = read_suite_folder(suite, "--suite")
    out = []
    for _, entry in entries:
        flips = [w for w in entry.working_pairs or () if w.tool == "flip"]
        if flips and entry.copies:
            out.append((suite / entry.copies[0], f"{flips[0].action_part},{flips[0].handle}"))
        elif entry.tool == "flip" and entry.working_pairs is None:
            out.append((suite / str(entry.file), ""))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Run the tries and write the results file; return the exit code."""
    parser = argparse.ArgumentParser(
        description="Designated flips with the egg moved off where it lay."
    )
    parser.add_argument("--suite", type=Path, default=DEFAULT_SUITE, help="suite folder")
    parser.add_argument("--tries", type=int, default=6, help="tries per flip scene [6]")
    parser.add_argument(
        "--radius-m", type=float, default=0.03, help="largest move of the egg, m [0.03]"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the moves [0]")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes [2]")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="results JSON")
    args = parser.parse_args(argv)
    check_out(parser, args.out)
    try:
        scenes = flip_scenes(args.suite)
    except ExecutiveError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not scenes:
        print(f"error: {args.suite}: no accepted flip scenes", file=sys.stderr)
        return 2
    jobs = draws(scenes, args.tries, args.radius_m, args.seed)
    started = time.perf_counter()
    results = []
    with worker_pool(args.jobs) as pool:
        for k, result in enumerate(pool.map(flip_try, *zip(*jobs, strict=True)), 1):
            results.append(result)
            print(
                f"[{k}/{len(jobs)}] {result['scene']} {result['distance_m']:.3f} m: "
                f"{result['outcome']}",
                flush=True,
            )
    worked = sum(r["outcome"] == Outcome.SUCCESS for r in results)
    report = {
        "benchmark": "flip_robustness",
        "when": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
        "suite": str(args.suite),
        "tries_per_scene": args.tries,
        "radius_m": args.radius_m,
        "seed": args.seed,
        "worked": worked,
        "tries": len(results),
        "wall_s": round(time.perf_counter() - started, 1),
        "results": results,
    }
    write_json(args.out, report, indent=1)
    print(f"{worked}/{len(results)} flips worked; wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
