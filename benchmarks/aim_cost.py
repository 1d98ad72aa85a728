"""What aiming at perception's estimates costs: the suites' working pairs, aimed both ways.

Run from the repository root with the project's virtual environment::

    .venv/bin/python -m benchmarks.aim_cost [--suite DIR] [--jobs 2]
        [--out benchmarks/results/aim_cost_<suite>.json]

Every working pair of every accepted scene (the suite's truth, found with the skills aimed at
the true bodies) is joined and used again in its copy 0, four ways, each in a fresh world:

- ``truth``: aimed at the simulator's bodies, as the suite's verification did;
- ``estimate``: aimed as the executive aims: at the two objects' model fits to the camera's
  first frame, bound by places told as ``run`` tells them (within the default prior jitter,
  seeded by the world), each fit near resting on the table plane the segmentation found set
  down on it (:func:`toolsmith.executive.estimates.rest_on`);
- ``estimate_exact``: the same with the true places and turns told (no jitter);
- ``estimate_fitted``: the ``estimate`` at the fit's own height, not set down on the table (as
  the executive aimed before the fix for flat parts fitted too high).

An estimate-aimed trial of an object the camera did not bind is counted as failed ("not
bound"). Reported: how many pairs work each way, the pairs that work aimed at the truth and not
at the estimate (with the failing reason and each estimate's error: the distance between the
model's box middle placed by the estimate and by the truth, and its x, y, z offset), and the
reasons. Writes
``--out`` and prints the counts.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from benchmarks.outputs import check_out, write_json

COMMAND = "python -m benchmarks.aim_cost"
"""How the results file names this benchmark's command."""

WAYS = ("truth", "estimate", "estimate_exact", "estimate_fitted")
"""How each pair is aimed (see the module docstring)."""


def _pairs(folder: Path) -> list[dict[str, Any]]:
    """Every working pair of every accepted scene, in copy 0, as picklable rows."""
    from toolsmith.executive.lab.scene_records import read_verification
    from toolsmith.executive.lab.suite_manifest import SuiteManifest

    manifest = SuiteManifest.read(folder / "manifest.json")
    rows = []
    for _, entry in manifest.accepted_scenes():
        stored = read_verification(folder / str(entry.verification)).verification
        file = folder / (stored.copies[0] if stored.copies else str(entry.file))
        for pair in stored.pairs:
            if pair.works:
                trial = pair.trials[0]
                rows.append({"scene": str(entry.scenario), "file": str(file),
                             "action_part": trial.action_part, "handle": trial.handle,
                             "tool": trial.tool, "stored": str(trial.outcome)})  # fmt: skip
    return rows


def _trial(row: dict[str, Any], way: str) -> dict[str, Any]:
    """Join and use the row's pair once, aimed ``way``; the outcome, reasons and errors."""
    import numpy as np

    from toolsmith.executive.behaviours.base import PRIOR_JITTER_M
    from toolsmith.executive.behaviours.robot import told_positions, told_yaws
    from toolsmith.executive.estimates import Estimator
    from toolsmith.manipulation.skills.context import SkillContext
    from toolsmith.manipulation.skills.geometry import body_pose, to_world
    from toolsmith.manipulation.skills.join import JoinSkill
    from toolsmith.manipulation.skills.results import run_skill
    from toolsmith.manipulation.skills.use import UseSkill
    from toolsmith.perception.segmentation import declared_objects, segment_scene
    from toolsmith.worlds.scenario import load_scenario
    from toolsmith.worlds.world import World

    names = (row["action_part"], row["handle"])
    with World.create(load_scenario(Path(row["file"]))) as world:
        ctx = SkillContext.from_world(world)
        errors: dict[str, float | None] = {}
        offsets: dict[str, list[float]] = {}
        if way != "truth":
            jitter = 0.0 if way == "estimate_exact" else PRIOR_JITTER_M
            told = told_positions(declared_objects(world.scenario), jitter, world.seed)
            segmentation = segment_scene(world.camera.capture(), told)
            scene = {o.name: o for o in segmentation.scene_objects()}
            plane = segmentation.cloud.plane if segmentation.cloud is not None else None
            estimator = Estimator(ctx.specs, told_yaws(world.scenario, jitter, world.seed))
            for name in names:
                if name not in scene:
                    errors[name] = None
                    continue
                support = None if way == "estimate_fitted" else plane
                estimate = ctx.estimates[name] = estimator.estimate(scene[name], support)
                low, high = ctx.spec(name).aabb_local
                middle = (np.asarray(low) + np.asarray(high)) / 2.0
                truth = to_world(body_pose(ctx.client_id, ctx.body(name)), middle)
                offset = to_world(estimate.frame, middle) - truth
                errors[name] = float(np.linalg.norm(offset))
                offsets[name] = [round(float(v), 5) for v in offset]
            if any(e is None for e in errors.values()):
                unbound = ", ".join(n for n, e in errors.items() if e is None)
                return {"way": way, "outcome": "attach_failed", "reason": f"not bound: {unbound}",
                        "errors_m": errors, "offsets_m": offsets}  # fmt: skip
        use = UseSkill(ctx, None, row["tool"])
        joined = run_skill(JoinSkill(ctx, *names))
        used = run_skill(use) if joined.success else None
    if not joined.success:
        outcome, reason = "attach_failed", joined.reason
    else:
        assert used is not None
        outcome, reason = ("success" if used.success else "use_failed"), used.reason
    return {"way": way, "outcome": outcome, "reason": reason, "errors_m": errors,
            "offsets_m": offsets}  # fmt: skip


def _run_row(row: dict[str, Any]) -> dict[str, Any]:
    """The row with its trial each way."""
    return {**row, "trials": {way: _trial(row, way) for way in WAYS}}


def main(argv: Sequence[str] | None = None) -> int:
    """Run every working pair each way and write the comparison."""
    from toolsmith.executive.lab.results_identity import code_version
    from toolsmith.worlds.scenario import DATA

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--suite", default="paper-sim", help="a shipped suite (default paper-sim)")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--out", type=Path, default=None, help="results JSON")
    args = parser.parse_args(argv)
    out = args.out or Path(f"benchmarks/results/aim_cost_{args.suite}.json")
    check_out(parser, out)
    started = time.monotonic()
    rows = _pairs(DATA / "suites" / args.suite)
    done = []
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for i, result in enumerate(pool.map(_run_row, rows), start=1):
            done.append(result)
            if i % 10 == 0 or i == len(rows):
                print(f"{i}/{len(rows)} pairs", flush=True)
    works = {way: sum(r["trials"][way]["outcome"] == "success" for r in done) for way in WAYS}
    lost = [r for r in done if r["trials"]["truth"]["outcome"] == "success"
            and r["trials"]["estimate"]["outcome"] != "success"]  # fmt: skip
    reasons = Counter(r["trials"]["estimate"]["reason"].split(":")[0][:60] for r in lost)
    write_json(out, {
        "command": " ".join([COMMAND, *(sys.argv[1:] if argv is None else argv)]),
        "commit": code_version().commit,
        "suite": args.suite,
        "seconds": round(time.monotonic() - started, 1),
        "pairs": len(done),
        "works": works,
        "lost_to_the_estimate": len(lost),
        "lost_reasons": dict(reasons.most_common()),
        "rows": done,
    })  # fmt: skip
    print(f"{len(done)} working pairs; work aimed at: " +
          ", ".join(f"{way} {works[way]}" for way in WAYS))  # fmt: skip
    print(f"work at the truth, not at the estimate: {len(lost)}; {dict(reasons.most_common())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
