"""Measure perception as issue 4 asks, in one run, and write benchmarks/results/perception.json.

The held-out variants are taken in sorted order: a frozenset's order changes with the string
hash seed, and with it the fresh clouds.

Run from the repository root with the project's virtual environment::

    .venv/bin/python -m benchmarks.perception_models [--models perception/models] [--quick]

1. ESF against PCL on the six real clouds (``benchmarks/esf_vs_pcl.py``), and the seconds per
   descriptor of a 10 000-point cloud (target under 50 ms).
2. The trained shape model (``--models``, written by ``toolsmith train``) on freshly generated
   clouds of the held-out (unseen) shape variants, with a seed the training never used: ROC AUC
   per part type (target >= 0.9) and the spread of its scores (mean score of fitting parts minus
   that of the others, per output), beside the spread of the authors' shape table.
3. Material and pierceability on the real spectra, leave-one-object-out
   (``benchmarks/material_loo.py``): accuracy per class.
4. Scene segmentation in the simulator over the six built-in scenarios
   (``benchmarks/segmentation.py``): share of visible objects recovered as one cluster bound to
   the right name (target >= 95 %), also before fragment merging.

Each sub-benchmark also writes its own detailed file in ``benchmarks/results``.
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

from benchmarks import esf_vs_pcl, material_loo, segmentation
from benchmarks.outputs import check_out, write_json
from toolsmith.perception.esf import esf_descriptor
from toolsmith.perception.model_folder import read_model_folder
from toolsmith.perception.shape.dataset import DatasetConfig, build_dataset
from toolsmith.perception.shape.labels import OUTPUTS
from toolsmith.perception.shape.metrics import shape_metrics
from toolsmith.perception.shape.models import load_shape_model
from toolsmith.perception.shape.variants import HELD_OUT_VARIANTS

REPO = Path(__file__).resolve().parent.parent

RESULTS = REPO / "benchmarks" / "results"
DEFAULT_MODELS = REPO / "perception" / "models"
SHARED = (REPO / ".." / "shared" / "data").resolve()
ESF_10K_TARGET_S = 0.05
AUC_TARGET = 0.9
SEGMENTATION_TARGET = 0.95
EVAL_SEED = 1000
"""Seed of the fresh held-out clouds; training uses seeds 0..a few."""


def esf_section(quick: bool) -> dict[str, Any]:
    """ESF agreement with PCL, and the time per 10k-point descriptor."""
    out = RESULTS / "esf_pcl.json"
    esf_vs_pcl.main(["--seeds", "2" if quick else "5", "--out", str(out)])
    detail = json.loads(out.read_text())
    rng = np.random.default_rng(0)
    # 10 000 points on the surface of a 20 x 10 x 5 cm box.
    faces = rng.integers(0, 3, 10_000)
    points = rng.uniform(-0.5, 0.5, (10_000, 3))
    points[np.arange(10_000), faces] = np.sign(points[np.arange(10_000), faces]) * 0.5
    points *= [0.2, 0.1, 0.05]
    times = []
    for seed in range(3 if quick else 10):
        started = time.perf_counter()
        esf_descriptor(points, seed)
        times.append(time.perf_counter() - started)
    return {
        "per_cloud_cosine": {c["cloud"]: c["cosine"] for c in detail["clouds"]},
        "mean_cosine": detail["summary"]["mean_cosine"],
        "min_cosine": detail["summary"]["min_cosine"],
        "seconds_10k_points": {"median": statistics.median(times), "min": min(times)},
        "target_seconds_10k": ESF_10K_TARGET_S,
        "meets_time_target": statistics.median(times) < ESF_10K_TARGET_S,
    }


def _authors_spread() -> dict[str, float] | None:
    """Max minus min of each column of the authors' shape table (None without the data)."""
    path = SHARED / "robogyver" / "scores" / "shape.csv"
    if not path.is_file():
        return None
    lines = [line.split(",") for line in path.read_text().splitlines() if line.strip()]
    header = [cell.strip() for cell in lines[0]]
    values = np.array([[float(c) for c in row[1:]] for row in lines[1:]])
    return {h: float(np.ptp(values[:, i])) for i, h in enumerate(header[1:])}


def shape_section(models: Path, quick: bool) -> dict[str, Any]:
    """The trained shape model on fresh clouds of the unseen variants."""
    folder = read_model_folder(models)
    manifest = folder.manifest
    model = load_shape_model(folder.shape_file)
    config = DatasetConfig(
        per_variant=4 if quick else 12, views_per_shape=4, variants=tuple(sorted(HELD_OUT_VARIANTS))
    )
    data = build_dataset(config, EVAL_SEED)
    started = time.perf_counter()
    probabilities = model.predict_batch(data.clouds())
    seconds = time.perf_counter() - started
    labels = np.asarray(data.labels)
    metrics = shape_metrics(probabilities, labels)
    spread = {}
    for i, name in enumerate(OUTPUTS):
        fits = labels[:, i] >= 0.5
        if fits.any() and (~fits).any():
            gap = probabilities[fits, i].mean() - probabilities[~fits, i].mean()
            spread[name] = round(float(gap), 4)
    aucs = {k: v["auc"] for k, v in metrics["outputs"].items()}  # type: ignore[attr-defined]
    return {
        "model": folder.chosen,
        "trained": {"seed": manifest.seed, "data_version": manifest.data_version},
        "eval_seed": EVAL_SEED,
        "variants": sorted(HELD_OUT_VARIANTS),
        "clouds": len(labels),
        "auc": aucs,
        "meets_auc_target": {k: (v is not None and v >= AUC_TARGET) for k, v in aucs.items()},
        "mean_auc": metrics["mean_auc"],
        "separation": spread,
        "authors_table_span": _authors_spread(),
        "seconds_per_cloud": seconds / max(len(labels), 1),
    }


def material_section() -> dict[str, Any] | None:
    """Leave-one-object-out accuracy on the real spectra (None without the data)."""
    if not (SHARED / "scio" / "everyday_objects.csv").is_file():
        return None
    out = RESULTS / "material_loo.json"
    material_loo.main(["--out", str(out)])
    loo = json.loads(out.read_text())["loo"]
    return {"overall": loo["overall"], "per_material": loo["per_material"]}


def segmentation_section(quick: bool) -> dict[str, Any]:
    """Objects recovered as one correctly bound cluster over the built-in scenarios."""
    out = RESULTS / "segmentation.json"
    argv = ["--seeds", "1" if quick else "3", "--repeats", "1", "--out", str(out)]
    segmentation.main(argv)
    detail = json.loads(out.read_text())
    objects = [o for run in detail["runs"] for o in run["objects"] if o["visible_pixels"] > 0]
    correct = [o for o in objects if o["correct"]]
    unmerged = [o for o in correct if not o.get("fragments_merged", 0)]
    share = len(correct) / len(objects)
    return {
        "visible_objects": len(objects),
        "recovered": len(correct),
        "share": share,
        "share_without_fragment_merging": len(unmerged) / len(objects),
        "meets_target": share >= SEGMENTATION_TARGET,
        "seconds_per_frame": detail["summary"]["seconds_per_frame"],
    }


def _commit() -> str:
    """The project's commit ("" outside git)."""
    done = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True, check=False
    )
    return done.stdout.strip()


def main(argv: Sequence[str] | None = None) -> int:
    """Run the four measurements and write the summary JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", type=Path, default=DEFAULT_MODELS, help="trained models")
    parser.add_argument("--quick", action="store_true", help="fewer seeds and clouds")
    parser.add_argument("--out", type=Path, default=RESULTS / "toolsmith.perception.json")
    args = parser.parse_args(argv)
    check_out(parser, args.out)
    started = time.perf_counter()
    result: dict[str, Any] = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "commit": _commit(),
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
        "load_average_start": [round(x, 2) for x in os.getloadavg()],
        "quick": args.quick,
        "esf": esf_section(args.quick),
        "shape": shape_section(args.models, args.quick),
        "material": material_section(),
        "segmentation": segmentation_section(args.quick),
    }
    result["wall_s"] = round(time.perf_counter() - started, 1)
    write_json(args.out, result, indent=1)
    print(json.dumps({k: result[k] for k in ("esf", "shape", "material", "segmentation")})[:3000])
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
