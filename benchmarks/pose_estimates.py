"""How far the skills' targets are from the truth: model-to-cloud pose estimates on a suite.

Run from the repository root with the project's virtual environment::

    .venv/bin/python -m benchmarks.pose_estimates [--suite DIR] [--out FILE.json]

For every accepted scene of the suite (default the shipped paper-sim), the scene is built, the
fixed camera's frame segmented with the told positions (`run`'s binding) and every bound object's
model registered to its cluster (:class:`toolsmith.executive.estimates.Estimator`, the turns the
robot is told as priors). The error of each estimate is what a skill aimed at it misses by: the
distance between the model's grasp-relevant point (its bounding box's middle) placed by the
estimate and by the simulator's truth, and between its farthest corner (which a wrong turn moves
most). Reported per family (catalogue, ycb, pybullet_data) with percentiles, and the share
within 1 cm and 2 cm. Writes ``benchmarks/results/pose_estimates_<suite>.json``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.outputs import check_out, write_json


def _scene_errors(file: Path) -> list[dict[str, Any]]:
    """Each bound object's estimate errors in one scene file."""
    from toolsmith.executive.behaviours.robot import told_yaws
    from toolsmith.executive.estimates import Estimator
    from toolsmith.manipulation.skills.context import SkillContext
    from toolsmith.manipulation.skills.geometry import body_pose, to_world
    from toolsmith.perception.segmentation import declared_objects, segment_scene
    from toolsmith.worlds.scenario import load_scenario
    from toolsmith.worlds.world import World

    scenario = load_scenario(file)
    with World.create(scenario) as world:
        ctx = SkillContext.from_world(world)
        segmentation = segment_scene(world.camera.capture(), declared_objects(world.scenario))
        estimator = Estimator(ctx.specs, told_yaws(world.scenario, 0.0, world.seed))
        rows = []
        for obj in segmentation.scene_objects():
            spec = ctx.spec(obj.name)
            fit = estimator.fit(obj)
            estimate = estimator.estimate(obj)
            truth = body_pose(ctx.client_id, ctx.body(obj.name))
            low, high = spec.aabb_local
            corners = np.array([[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1])
                                for z in (low[2], high[2])])  # fmt: skip
            middle = (low + high) / 2.0
            moved = [to_world(estimate.frame, c) - to_world(truth, c) for c in corners]
            corner_error = max(float(np.linalg.norm(m)) for m in moved)
            rows.append({
                "scene": file.stem,
                "object": obj.name,
                "family": spec.family,
                "points": len(obj.points_world),
                "middle_m": float(np.linalg.norm(to_world(estimate.frame, middle)
                                                 - to_world(truth, middle))),
                "corner_m": corner_error,
                "rms_m": fit.rms_m,
                "inliers": fit.inlier_share,
            })  # fmt: skip
    return rows


def _summary(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Percentiles and shares of the errors of some estimates."""
    out: dict[str, Any] = {"estimates": len(rows)}
    for key in ("middle_m", "corner_m"):
        values = sorted(r[key] for r in rows)
        out[key] = {
            "median": round(statistics.median(values), 4),
            "p90": round(float(np.percentile(values, 90)), 4),
            "max": round(values[-1], 4),
            "within_1cm": round(sum(v <= 0.01 for v in values) / len(values), 3),
            "within_2cm": round(sum(v <= 0.02 for v in values) / len(values), 3),
        }
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Estimate every object of every accepted scene, print the summary, write the JSON."""
    from toolsmith.executive.lab.suite_manifest import SuiteManifest
    from toolsmith.worlds.scenario import DATA

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--suite", type=Path, default=DATA / "suites" / "paper-sim",
                        help="a built suite folder (default: the shipped paper-sim)")  # fmt: skip
    parser.add_argument(
        "--out", type=Path, default=None,
        help="JSON file (default: benchmarks/results/pose_estimates_SUITE.json)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    out = args.out or Path("benchmarks/results") / f"pose_estimates_{args.suite.name}.json"
    check_out(parser, out)
    if not (args.suite / "manifest.json").is_file():
        parser.error(f"{args.suite}: no manifest.json (a built suite folder)")
    manifest = SuiteManifest.read(args.suite / "manifest.json")
    started = time.perf_counter()
    rows: list[dict[str, Any]] = []
    scenes = [entry for _, entry in manifest.accepted_scenes()]
    for i, entry in enumerate(scenes, 1):
        rows += _scene_errors(args.suite / str(entry.file))
        print(f"\r{i}/{len(scenes)} scenes", end="", flush=True)
    print()
    families = sorted({r["family"] for r in rows})
    summary = {"all": _summary(rows), **{f: _summary([r for r in rows if r["family"] == f])
                                         for f in families}}  # fmt: skip
    for name, s in summary.items():
        middle, corner = s["middle_m"], s["corner_m"]
        print(f"{name}: {s['estimates']} estimates; middle median "
              f"{1000 * middle['median']:.1f} mm, p90 {1000 * middle['p90']:.1f} mm, within 1 cm "
              f"{middle['within_1cm']:.0%}; corner median {1000 * corner['median']:.1f} mm, "
              f"within 2 cm {corner['within_2cm']:.0%}")  # fmt: skip
    write_json(out, {"suite": str(args.suite), "seconds": round(time.perf_counter() - started, 1),
                     "summary": summary, "estimates": rows})  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
