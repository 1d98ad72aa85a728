"""Benchmark the ESF descriptor against PCL's on the six recorded real scans.

Run from the repository root with the project's virtual environment::

    .venv/bin/python -m benchmarks.esf_vs_pcl [--seeds 5] [--repeats 5]
        [--data ../shared/data/real_scans] [--out benchmarks/results/esf_pcl.json]

For each cloud listed in ``pcl_esf_sample.csv`` (PCL's ``ESFEstimation`` output, sampled with a
clock seed) the cloud is read with ``perception.io.ply`` and its descriptor computed with
``perception.esf`` for seeds ``0 .. seeds-1``. Reported per cloud: the cosine similarity to PCL's
row for seed 0 and its mean and minimum over the seeds; the cosine of each of the ten 64-bin
blocks (seed 0); the block sums, ours and PCL's; our own sampling noise (the cosine between
seeds 0 and 1), the ceiling any sampled reimplementation can reach against one PCL draw; and
the seconds per descriptor (the minimum and median over ``repeats`` timed runs, reading excluded).
Targets (issue): a mean cosine of at least 0.95 over the six clouds, under 0.2 s per cloud.

As a diagnostic, the seed-0 cosine is also given for the cloud without its last vertex: in
``purple_block.ply`` that vertex lies off the 1 mm depth grid of all the others and PCL's row
agrees with the cloud without it (the file seems to carry a vertex added after PCL ran).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from benchmarks.outputs import check_out, write_json
from toolsmith.perception.esf import BINS, ESF_BLOCKS, esf_descriptor
from toolsmith.perception.io.esf_csv import read_features_csv
from toolsmith.perception.io.ply import read_ply

REPO = Path(__file__).resolve().parent.parent

MEAN_COSINE_TARGET = 0.95
SECONDS_TARGET = 0.2
DEFAULT_DATA = (REPO / ".." / "shared" / "data" / "real_scans").resolve()
DEFAULT_OUT = REPO / "benchmarks" / "results" / "esf_pcl.json"


def cosine(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    """Cosine similarity of two vectors (0 when either is all zero)."""
    norm = float(np.linalg.norm(a) * np.linalg.norm(b))
    return float(a @ b / norm) if norm > 0 else 0.0


def blocks(d: NDArray[np.float64]) -> list[NDArray[np.float64]]:
    """The ten 64-bin blocks of a descriptor."""
    return [d[i * BINS : (i + 1) * BINS] for i in range(len(ESF_BLOCKS))]


def timed(points: NDArray[np.float64], repeats: int) -> dict[str, float]:
    """Minimum and median wall seconds of ``esf_descriptor`` over ``repeats`` runs."""
    times = []
    for seed in range(repeats):
        started = time.perf_counter()
        esf_descriptor(points, seed=100 + seed)
        times.append(time.perf_counter() - started)
    return {"min_s": round(min(times), 4), "median_s": round(statistics.median(times), 4)}


def one_cloud(
    name: str, pcl: NDArray[np.float64], data: Path, seeds: int, repeats: int
) -> dict[str, Any]:
    """All measurements of one cloud."""
    started = time.perf_counter()
    points = read_ply(data / name).points
    read_s = time.perf_counter() - started
    ours = [esf_descriptor(points, seed=s) for s in range(max(seeds, 2))]
    per_seed = [cosine(d, pcl) for d in ours[:seeds]]
    return {
        "cloud": name,
        "points": int(points.shape[0]),
        "cosine": round(per_seed[0], 5),
        "cosine_mean_over_seeds": round(float(np.mean(per_seed)), 5),
        "cosine_min_over_seeds": round(float(np.min(per_seed)), 5),
        "self_cosine_seed0_seed1": round(cosine(ours[0], ours[1]), 5),
        "cosine_without_last_vertex": round(cosine(esf_descriptor(points[:-1], seed=0), pcl), 5),
        "block_cosine": {
            block: round(cosine(a, b), 4)
            for block, a, b in zip(ESF_BLOCKS, blocks(ours[0]), blocks(pcl), strict=True)
        },
        "block_sum_ours": {
            b: round(float(x.sum()), 5) for b, x in zip(ESF_BLOCKS, blocks(ours[0]), strict=True)
        },
        "block_sum_pcl": {
            b: round(float(x.sum()), 5) for b, x in zip(ESF_BLOCKS, blocks(pcl), strict=True)
        },
        "read_s": round(read_s, 4),
        **timed(points, repeats),
    }


def summary(clouds: list[dict[str, Any]]) -> dict[str, Any]:
    """Means and minima over the clouds, and whether the targets are met."""
    cos = [c["cosine"] for c in clouds]
    median_s = [c["median_s"] for c in clouds]
    return {
        "mean_cosine": round(float(np.mean(cos)), 5),
        "min_cosine": round(float(np.min(cos)), 5),
        "mean_cosine_over_seeds": round(
            float(np.mean([c["cosine_mean_over_seeds"] for c in clouds])), 5
        ),
        "mean_self_cosine": round(
            float(np.mean([c["self_cosine_seed0_seed1"] for c in clouds])), 5
        ),
        "mean_block_cosine": {
            b: round(float(np.mean([c["block_cosine"][b] for c in clouds])), 4) for b in ESF_BLOCKS
        },
        "seconds_per_cloud_median": round(float(np.mean(median_s)), 4),
        "seconds_per_cloud_max_median": round(float(np.max(median_s)), 4),
        "mean_cosine_target": MEAN_COSINE_TARGET,
        "seconds_target": SECONDS_TARGET,
        "meets_cosine_target": bool(np.mean(cos) >= MEAN_COSINE_TARGET),
        "meets_seconds_target": bool(np.max(median_s) < SECONDS_TARGET),
    }


def _git(*args: str) -> str:
    """Standard output of a git command in the repository ("" if git fails)."""
    result = subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True, check=False)
    return result.stdout.strip()


def machine() -> dict[str, Any]:
    """Machine, interpreter, numpy version, load and project commit."""
    return {
        "nproc": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "platform": platform.platform(),
        "load_average_start": [round(x, 2) for x in os.getloadavg()],
        "toolsmith_commit": _git("rev-parse", "HEAD") or None,
        "toolsmith_uncommitted_paths": [
            line[3:] for line in _git("status", "--porcelain").splitlines()
        ],
    }


def table(clouds: list[dict[str, Any]]) -> str:
    """A plain-text table of the headline numbers."""
    columns = ("cloud", "points", "cos", "cos~seeds", "self", "-last", "s/cloud")
    lines = [f"{columns[0]:18} {columns[1]:>6} " + " ".join(f"{c:>9}" for c in columns[2:])]
    keys = (
        "cosine",
        "cosine_mean_over_seeds",
        "self_cosine_seed0_seed1",
        "cosine_without_last_vertex",
        "median_s",
    )
    for c in clouds:
        numbers = " ".join(f"{c[k]:9.4f}" for k in keys)
        lines.append(f"{c['cloud']:18} {c['points']:6d} {numbers}")
    worst = {b: min(c["block_cosine"][b] for c in clouds) for b in ESF_BLOCKS}
    lines.append("lowest block cosine: " + ", ".join(f"{b} {v:.3f}" for b, v in worst.items()))
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and write the JSON report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA, help="folder with the scans")
    parser.add_argument("--seeds", type=int, default=5, help="sampling seeds per cloud")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs per cloud")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    check_out(parser, args.out)
    csv_path = args.data / "pcl_esf_sample.csv"
    if not csv_path.is_file():
        sys.exit(
            f"esf_vs_pcl.py: {csv_path} not found; the benchmark needs ../shared/data/real_scans"
        )
    report: dict[str, Any] = {
        "benchmark": "esf_vs_pcl",
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine(),
        "seeds": args.seeds,
        "repeats": args.repeats,
    }
    clouds = [
        one_cloud(r.name, r.features, args.data, args.seeds, args.repeats)
        for r in read_features_csv(csv_path)
    ]
    report["summary"] = summary(clouds)
    report["clouds"] = clouds
    write_json(args.out, report, indent=1)
    print(table(clouds))
    print(json.dumps({k: v for k, v in report["summary"].items() if k != "mean_block_cosine"}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
