"""Benchmark perception's segmentation: objects bound correctly, centroid error, time per frame.

Run from the repository root with the project's virtual environment::

    .venv/bin/python -m benchmarks.segmentation [--seeds 3] [--jitter-m 0.02] [--repeats 3]
        [--out benchmarks/results/segmentation.json]

For each built-in scenario the world is built in DIRECT mode and the fixed camera takes one
noisy frame; ``perception.segmentation.segment_scene`` binds clusters to the scenario's
declared objects (names and positions as written in the scenario file). Run 0 of a scenario is
the scenario as written; runs 1 .. seeds-1 use the next seeds (fresh depth noise) and jitter
every object by up to ``--jitter-m`` in x and y, so that the declared positions are off.

Scoring uses PyBullet's segmentation mask of the same camera, rendered without noise, and
never reaches perception: each perceived point takes the body of the nearest noise-free
labelled point, and a binding is correct when its cluster's majority body is the bound object.
Reported per object: visible pixels, bound, correct, purity (the majority's share), coverage
(the share of the object's noise-free points within 6 mm of its cluster), centroid error
against the centroid of its visible noise-free points, and the horizontal distance to its true
centre of mass. Time per frame is the median over ``--repeats`` runs of the pipeline on the
same frame, split into the cloud (back-projection, table removal) and clustering plus binding.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as p
from scipy.spatial import cKDTree

from benchmarks.outputs import check_out, write_json
from toolsmith.perception.point_cloud import extract_object_points
from toolsmith.perception.segmentation import (
    SceneSegmentation,
    bind_clusters,
    cluster_points,
    declared_objects,
)
from toolsmith.perception.synthetic_scenes import TrueLabels, true_labels
from toolsmith.worlds.camera import CameraFrame
from toolsmith.worlds.scenario import builtin_scenarios, load_scenario
from toolsmith.worlds.world import World, WorldConfig

REPO = Path(__file__).resolve().parent.parent

DEFAULT_OUT = REPO / "benchmarks" / "results" / "segmentation.json"
COVERAGE_RADIUS_M = 0.006


def _segment(world: World, frame: CameraFrame) -> tuple[SceneSegmentation, float, float]:
    """Run the pipeline once; return the result and the seconds of its two stages."""
    started = time.perf_counter()
    cloud = extract_object_points(frame)
    middle = time.perf_counter()
    result = bind_clusters(cluster_points(cloud.points), declared_objects(world.scenario))
    return result, middle - started, time.perf_counter() - middle


def _body_names(world: World) -> dict[int, str]:
    """Body id -> what it is, for naming unmatched clusters."""
    names = {body: name for name, body in world.bodies.items()}
    names[world.table_id] = "table"
    names[world.robot_id] = "robot"
    names[world.plane_id] = "floor"
    for prop in world.props:
        names.update({body: f"prop:{prop.kind}" for body in prop.body_ids})
    return names


def _object_score(
    world: World, name: str, result: SceneSegmentation, truth: TrueLabels
) -> dict[str, Any]:
    """The numbers of one declared object."""
    body = world.bodies[name]
    pixels = truth.visible_pixels(body)
    score: dict[str, Any] = {"name": name, "visible_pixels": pixels, "bound": False}
    if name not in result.bindings:
        score["correct"] = False
        return score
    points = result.bindings[name].cluster.points
    majority, purity = truth.majority(points)
    com, _ = p.getBasePositionAndOrientation(body, physicsClientId=world.client_id)
    score.update(bound=True, correct=majority == body, purity=round(purity, 3))
    score["cluster_points"] = len(points)
    score["fragments_merged"] = result.bindings[name].fragments
    if pixels:
        own = truth.points[truth.bodies == body]
        near, _ = cKDTree(points).query(own, distance_upper_bound=COVERAGE_RADIUS_M)
        score["coverage"] = round(float(np.mean(np.isfinite(near))), 3)
        error = np.linalg.norm(points.mean(axis=0) - truth.visible_centroid(body))
        score["centroid_error_m"] = round(float(error), 4)
    score["com_xy_error_m"] = round(float(np.hypot(*(points.mean(axis=0)[:2] - com[:2]))), 4)
    return score


def _run(name: str, seed_offset: int, jitter_m: float, repeats: int) -> dict[str, Any]:
    """Build one world, take a frame, segment it ``repeats`` times and score the result."""
    scenario = load_scenario(name)
    config = WorldConfig(pose_jitter_m=jitter_m if seed_offset else 0.0)
    with World.create(scenario, seed=scenario.seed + seed_offset, config=config) as world:
        frame = world.camera.capture()
        truth = true_labels(world)
        timings = []
        for _ in range(repeats):
            result, cloud_s, bind_s = _segment(world, frame)
            timings.append((cloud_s + bind_s, cloud_s, bind_s))
        total_s, cloud_s, bind_s = sorted(timings)[len(timings) // 2]
        objects = [_object_score(world, n, result, truth) for n in scenario.object_names]
        names = _body_names(world)
        unnamed = []
        for cluster in result.unmatched_clusters:
            body, share = truth.majority(cluster.points)
            label = names.get(body, f"body {body}")
            unnamed.append(
                {"points": len(cluster.points), "majority": label, "share": round(share, 3)}
            )
    return {
        "scenario": name,
        "seed": scenario.seed + seed_offset,
        "jitter_m": config.pose_jitter_m,
        "objects": objects,
        "unmatched_objects": list(result.unmatched_objects),
        "unmatched_clusters": unnamed,
        "seconds": {
            "total": round(total_s, 3),
            "cloud": round(cloud_s, 3),
            "bind": round(bind_s, 3),
        },
    }


def _summary(runs: list[dict[str, Any]]) -> dict[str, Any]:
    objects = [o for run in runs for o in run["objects"]]
    bound = [o for o in objects if o["bound"]]
    errors = [o["centroid_error_m"] for o in bound if "centroid_error_m" in o]
    com_errors = [o["com_xy_error_m"] for o in bound]
    seconds = [run["seconds"]["total"] for run in runs]
    return {
        "runs": len(runs),
        "objects": len(objects),
        "visible": sum(o["visible_pixels"] > 0 for o in objects),
        "bound": len(bound),
        "bound_correctly": sum(o["correct"] for o in objects),
        "fragments_merged": sum(o.get("fragments_merged", 0) for o in bound),
        "median_purity": statistics.median(o["purity"] for o in bound) if bound else None,
        "min_purity": min((o["purity"] for o in bound), default=None),
        "median_coverage": statistics.median(o["coverage"] for o in bound if "coverage" in o),
        "centroid_error_m": {
            "median": round(statistics.median(errors), 4),
            "p90": round(float(np.percentile(errors, 90)), 4),
            "max": round(max(errors), 4),
        },
        "com_xy_error_m": {
            "median": round(statistics.median(com_errors), 4),
            "max": round(max(com_errors), 4),
        },
        "seconds_per_frame": {
            "median": round(statistics.median(seconds), 3),
            "max": round(max(seconds), 3),
        },
        "unmatched_clusters_by_majority": _count(
            c["majority"].split(":")[0] for run in runs for c in run["unmatched_clusters"]
        ),
    }


def _count(labels: Any) -> dict[str, int]:
    counts: dict[str, int] = {}
    for label in labels:
        counts[label] = counts.get(label, 0) + 1
    return dict(sorted(counts.items()))


def _table(runs: list[dict[str, Any]]) -> str:
    head = (
        f"{'scenario':<24} {'seed':>4} {'vis':>4} {'bound':>5} {'ok':>3} {'cen mm':>7} "
        f"{'max mm':>7} {'s/frame':>8}  unnamed clusters"
    )
    lines = [head, "-" * len(head)]
    for run in runs:
        objs = run["objects"]
        errors = [o["centroid_error_m"] * 1000 for o in objs if "centroid_error_m" in o]
        unnamed = ", ".join(c["majority"] for c in run["unmatched_clusters"]) or "-"
        visible = sum(o["visible_pixels"] > 0 for o in objs)
        lines.append(
            f"{run['scenario']:<24} {run['seed']:>4} {visible:>4} "
            f"{sum(o['bound'] for o in objs):>5} {sum(o['correct'] for o in objs):>3} "
            f"{statistics.median(errors):>7.1f} {max(errors):>7.1f} "
            f"{run['seconds']['total']:>8.3f}  {unnamed}"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark, print a table and write the JSON results."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3, help="runs per scenario")
    parser.add_argument("--jitter-m", type=float, default=0.02, help="pose jitter of runs 1..")
    parser.add_argument("--repeats", type=int, default=3, help="timed pipeline runs per frame")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="results file")
    args = parser.parse_args(argv)
    check_out(parser, args.out)
    if args.seeds < 1 or args.repeats < 1:
        parser.error("--seeds and --repeats must be >= 1")
    runs = [
        _run(name, offset, args.jitter_m, args.repeats)
        for name in builtin_scenarios()
        for offset in range(args.seeds)
    ]
    report = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "load_average_1min": os.getloadavg()[0],
        },
        "settings": {"seeds": args.seeds, "jitter_m": args.jitter_m, "repeats": args.repeats},
        "summary": _summary(runs),
        "runs": runs,
    }
    write_json(args.out, report, indent=1)
    print(_table(runs))
    print(json.dumps(report["summary"]))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
