"""Leave-one-object-out accuracy of the material classifier on the real SCiO spectra.

Run from the repository root with the project's virtual environment (default output
benchmarks/results/material_loo.json)::

    .venv/bin/python -m benchmarks.material_loo [--seed 0] [--out FILE.json]

Every real object of ``../shared/data/scio/everyday_objects.csv`` whose material is one of the
six classes (foam, plastic, ceramic; the two skin objects are not) is held out in turn: a model
with the default configuration is trained on the other real objects plus the simulated spectra
and classifies the held-out object's scans. The default configuration was fixed before the
first run and is not tuned on these results. The script also trains the model on all the real
objects once, reports its training time, and scores it on the simulated world's catalogue
objects (an in-simulation number, not a held-out one for the real-backed materials).
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import time
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path

from benchmarks.outputs import check_out, write_json
from toolsmith.perception.material.evaluation import (
    ObjectResult,
    catalogue_accuracy,
    leave_one_object_out,
    report_to_json,
)
from toolsmith.perception.material.network import MaterialModelConfig
from toolsmith.perception.material.spectra import read_scio_csv
from toolsmith.perception.material.training import train_material_model
from toolsmith.worlds.spectrometer import DEFAULT_SCANS_PATH, Spectrometer

REPO = Path(__file__).resolve().parent.parent

SOURCES = (
    "benchmarks/material_loo.py",
    "perception/errors.py",
    "perception/material",
    "worlds/catalogue.py",
    "worlds/data/objects",
    "worlds/materials.py",
    "worlds/scio.py",
    "worlds/spectral_models.py",
    "worlds/spectral_noise.py",
    "worlds/spectrometer.py",
)
"""Files whose changes can change the results (for the ``+dirty`` mark)."""

CATALOGUE_READINGS = 5
"""Readings per catalogue object for the in-simulation accuracy."""


def _commit() -> str:
    """Return the checked-out commit, with ``+dirty`` when a file the results depend on changed."""

    def git(*args: str) -> str:
        return subprocess.run(
            ["git", *args], cwd=REPO, capture_output=True, text=True, check=False
        ).stdout.strip()

    dirty = git("status", "--porcelain", "--", *SOURCES)
    return git("rev-parse", "HEAD") + ("+dirty" if dirty else "")


def _print_progress(result: ObjectResult) -> None:
    """Print one held-out object's line."""
    print(
        f"{result.object_name:>22} {result.material:>8}: material {result.material_correct}/"
        f"{result.scans}, pierce {result.pierce_correct}/{result.scans}, "
        f"predicted {dict((k, v) for k, v in result.predicted.items() if v)} "
        f"({result.train_seconds:.1f} s)",
        flush=True,
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run the evaluation and write the JSON report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--scans", type=Path, default=DEFAULT_SCANS_PATH.resolve())
    parser.add_argument("--out", type=Path, default=REPO / "benchmarks/results/material_loo.json")
    args = parser.parse_args(argv)
    check_out(parser, args.out)
    config = MaterialModelConfig()
    real = read_scio_csv(args.scans)
    start = time.perf_counter()
    report = leave_one_object_out(real, config, args.seed, progress=_print_progress)
    loo_seconds = time.perf_counter() - start
    full_model, full_metrics = train_material_model(config, args.seed, real=real)
    loo = report_to_json(report)
    world = Spectrometer(scans_path=args.scans, seed=args.seed + 1)
    in_simulation = catalogue_accuracy(full_model, world, CATALOGUE_READINGS)
    result = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "commit": _commit(),
        "machine": {"python": platform.python_version(), "processor": platform.machine()},
        "scans_file": args.scans.name,
        "config": config.to_json(),
        "loo": loo,
        "loo_wall_seconds": loo_seconds,
        "full_model": full_metrics.to_json(),
        "catalogue_in_simulation": {
            "note": "full model on the simulated world's catalogue readings (spectrometer seed "
            "= seed + 1); foam/plastic/ceramic readings are noisy copies of real scans the full "
            "model trained on, so those are not held-out numbers",
            "readings_per_object": CATALOGUE_READINGS,
            "per_material": in_simulation,
        },
    }
    write_json(args.out, result, indent=1)
    summary = {"overall": loo["overall"], "per_material": loo["per_material"]}
    print(json.dumps({**summary, "full_model_train_seconds": full_metrics.seconds}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
