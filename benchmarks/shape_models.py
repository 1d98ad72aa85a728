"""Benchmark the shape-fitness models: default training, held-out metrics and real-scan scores.

Run from the repository root with the project's virtual environment::

    .venv/bin/python -m benchmarks.shape_models [--config default] [--seed 0]
        [--models perception/models] [--out benchmarks/results/shape_models.json]

It runs ``perception.training.train_perception`` (data generation, ESF features, both shape
models, the material model), writing the models and their manifest to ``--models``. It then
reports, per kind, the metrics on the held-out variants (shapes never trained on), the chosen
kind, the seconds of each stage, and the seven scores of both kinds on the six real partial
clouds of ``../shared/data/real_scans`` (all distractors: beans tin, donut, gelatin box, popcorn,
purple block, white bread), together with the authors' scores for them from
``../shared/data/robogyver/scores/shape.csv``. Target (issue): the whole training under 20 minutes
on the project's 2-core machine.
"""

from __future__ import annotations

import argparse
import csv
import os
import platform
import resource
import sys
import time
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from benchmarks.outputs import check_out, write_json
from toolsmith.perception.io.ply import read_ply
from toolsmith.perception.model_folder import shape_kind_file
from toolsmith.perception.shape.labels import OUTPUTS
from toolsmith.perception.shape.models import load_shape_model
from toolsmith.perception.training import train_perception

REPO = Path(__file__).resolve().parent.parent

DATA = REPO.parent / "shared" / "data"
DEFAULT_OUT = REPO / "benchmarks" / "results" / "shape_models.json"
DEFAULT_MODELS = REPO / "perception" / "models"
TRAINING_TARGET_S = 20 * 60.0
ACTIONS = ("hit", "screw", "scoop", "flip", "rake", "squeegee")
HIGH = 0.5


def _progress() -> Any:
    """Return a callback that prints a line when a stage starts or advances by a tenth."""
    last: dict[str, int] = {}

    def report(stage: str, done: int, total: int) -> None:
        step = max(1, total // 10)
        if done == total or done // step != last.get(stage, -1):
            last[stage] = done // step
            print(f"  {stage}: {done}/{total}", flush=True)

    return report


def _cpu_seconds() -> float:
    """Return the CPU seconds used so far by this process and its finished worker processes."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def _authors_scores() -> dict[str, dict[str, float]]:
    """Return the authors' shape scores by object name (empty if the file is absent)."""
    path = DATA / "robogyver" / "scores" / "shape.csv"
    if not path.exists():
        return {}
    with path.open(newline="") as handle:
        rows = list(csv.reader(handle))
    header = [cell.strip() for cell in rows[0]]
    return {
        row[0].strip().removesuffix(".ply"): {
            header[i]: float(row[i]) for i in range(1, len(header))
        }
        for row in rows[1:]
    }


def _real_scores(models_dir: Path, kinds: Sequence[str]) -> dict[str, Any]:
    """Score every real scan with every trained kind."""
    scans = sorted((DATA / "real_scans").glob("*.ply"))
    models = {kind: load_shape_model(models_dir / shape_kind_file(kind)) for kind in kinds}
    authors = _authors_scores()
    table: dict[str, Any] = {}
    for path in scans:
        cloud = read_ply(path)
        entry: dict[str, Any] = {"points": len(cloud)}
        for kind, model in models.items():
            entry[kind] = {k: round(v, 4) for k, v in model.predict(cloud.points).items()}
        if path.stem in authors:
            entry["authors"] = authors[path.stem]
        table[path.stem] = entry
    return table


def _high_counts(real: dict[str, Any], kinds: Sequence[str]) -> dict[str, Any]:
    """Count, per kind, the (scan, action) pairs scored at least HIGH (all scans distract)."""
    out: dict[str, Any] = {}
    for kind in kinds:
        pairs = [
            f"{name}:{action}"
            for name, entry in real.items()
            for action in ACTIONS
            if entry[kind][action] >= HIGH
        ]
        out[kind] = {"high_pairs": pairs, "count": len(pairs), "of": len(real) * len(ACTIONS)}
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="default", help="training config (default, fast)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--models", type=Path, default=DEFAULT_MODELS, help="model folder")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    check_out(parser, args.out)
    check_out(parser, args.models, "--models", folder=True)
    print(f"training perception models ({args.config}, seed {args.seed}) into {args.models}")
    start, cpu_start = time.perf_counter(), _cpu_seconds()
    report = train_perception(args.models, args.config, args.seed, progress=_progress())
    wall, cpu = time.perf_counter() - start, _cpu_seconds() - cpu_start
    manifest = report.manifest
    trained = dict(manifest.shape.kinds or {})
    kinds = list(trained)
    real = _real_scores(args.models, kinds) if (DATA / "real_scans").is_dir() else {}
    files = {p.name: p.stat().st_size for p in sorted(args.models.glob("*.pt"))}
    result = {
        "benchmark": "shape_models",
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count()},
        "config": args.config,
        "seed": args.seed,
        "outputs": list(OUTPUTS),
        "chosen": report.chosen,
        "selection": manifest.shape.selection,
        "data_version": manifest.data_version,
        "dataset": manifest.dataset,
        "seconds": manifest.seconds,
        "training_wall_s": round(wall, 1),
        "training_cpu_s": round(cpu, 1),
        "load_average_1_5_15": [round(x, 2) for x in os.getloadavg()],
        "training_target_s": TRAINING_TARGET_S,
        "held_out": {k: (v.metrics or {})["held_out"] for k, v in trained.items()},
        "train": {k: (v.metrics or {})["train"] for k, v in trained.items()},
        "held_out_by_variant": {
            k: (v.metrics or {})["held_out_by_variant"] for k, v in trained.items()
        },
        "real_scans": real,
        "real_scans_high": _high_counts(real, kinds) if real else {},
        "model_files_bytes": files,
    }
    write_json(args.out, result, indent=2)
    for kind, metrics in result["held_out"].items():
        aucs = " ".join(
            f"{o}={m['auc']:.3f}" if m["auc"] is not None else f"{o}=n/a"
            for o, m in metrics["outputs"].items()
        )
        print(f"{kind}: held-out mean AUC {metrics['mean_auc']:.3f} ({aucs})")
    print(
        f"chosen: {report.chosen}; training {wall:.0f} s wall, {cpu:.0f} CPU s "
        f"(target {TRAINING_TARGET_S:.0f} s)"
    )
    for name, entry in real.items():
        scores = " ".join(f"{a}={entry[report.chosen][a]:.2f}" for a in (*ACTIONS, "handle"))
        print(f"  {name}: {scores}")
    print(f"wrote {args.out}")
    return 0 if wall < TRAINING_TARGET_S else 1


if __name__ == "__main__":
    sys.exit(main())
