"""``toolsmith features``, ``score`` and ``train``: perception as tools of their own.

Each command imports perception (open3d, torch) only when it runs, so the planner's commands do
not pay for them.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from toolsmith.executive.cli.options import (
    Subcommands,
    add_command,
    models_option,
    out_option,
    seed_option,
)
from toolsmith.perception.model_folder import DEFAULT_MODELS_DIR

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray


def register(commands: Subcommands) -> None:
    """Add ``toolsmith features``, ``score`` and ``train``.

    Args:
        commands: The top-level subparsers.
    """
    features = add_command(
        commands,
        "features",
        help="write the ESF shape descriptor of every .ply cloud in a folder",
        description="Read every .ply point cloud (ASCII or binary) in DIR and write one row per "
        "cloud with its 640-value Ensemble of Shape Functions descriptor, in the layout of PCL's "
        "ESFEstimation tables (Name = file name, then Feature1..Feature640).",
        epilog="example: toolsmith features --clouds ../shared/data/real_scans --out esf.csv",
        parents=[out_option("FILE.csv", "table to write"), seed_option(0, "sampling seed")],
    )
    features.add_argument("--clouds", required=True, metavar="DIR", help="folder of .ply files")
    features.set_defaults(handler=features_command)
    _score_parser(commands)
    _train_parser(commands)


def _train_parser(commands: Subcommands) -> None:
    """Add ``toolsmith train``."""
    train = add_command(
        commands,
        "train",
        help="train the perception models (shape and material) from generated data",
        description="Generate synthetic partial point clouds of procedural parts and "
        "distractors, train the ESF + MLP and PointNet shape models, keep the better one on "
        "held-out unseen shapes, train the material and pierceability classifier on the real "
        "SCiO spectra and the world's spectrum model, and write the models with manifest.json "
        "(data version, seed, config, metrics, seconds). 'default' takes about ten minutes on "
        "two CPU cores; 'fast' seconds (small models for tests).",
        epilog="example: toolsmith train --config fast --out /tmp/models",
        parents=[
            out_option(
                "DIR",
                "folder to write (default: perception/models, which score and run read)",
                required=False,
            ),
            seed_option(0, "seed of data and weights"),
        ],
    )
    train.add_argument(
        "--config", default="default", choices=("default", "fast"), help="model sizes"
    )
    train.set_defaults(handler=train_command)


def _score_parser(commands: Subcommands) -> None:
    """Add ``toolsmith score``."""
    score = add_command(
        commands,
        "score",
        help="score real point clouds and spectra into the authors' five score tables",
        description="Read every .ply cloud in --clouds (ASCII or binary) and the SCiO export "
        "--spectra (metadata rows, a header with 'spectrum_0 + 740' ..., the object name in "
        "column 'Object' or 'Object Name'; an object's scans are averaged), score each object "
        "with the trained perception models (shape fitness per action and as a handle, "
        "material and pierceability from the spectrum, pliers/tongs grasps on the cloud), and "
        "write shape.csv, material_class.csv, pierce.csv, grasp.csv and magnets.csv in the "
        "authors' formats, ready for `toolsmith bench real --scores DIR`. Every object needs "
        "a cloud and a spectrum. Magnets are declared, not sensed: --magnets gives a "
        "Name,magnets table, else every object has none.",
        epilog="example: toolsmith score --clouds ../shared/data/real_scans --spectra "
        "../shared/data/real_scans/scio_sample.csv --out scores/ --from "
        "../shared/data/robogyver/scores --keep material_class,pierce",
        parents=[out_option("DIR", "score folder to write"), models_option()],
    )
    score.add_argument("--clouds", required=True, metavar="DIR", help="folder of .ply clouds")
    score.add_argument("--spectra", required=True, metavar="CSV", help="SCiO export")
    score.add_argument(
        "--magnets", default=None, metavar="CSV", help="Name,magnets table (default: no magnets)"
    )
    score.add_argument(
        "--from",
        dest="keep_from",
        default=None,
        metavar="DIR",
        help="another score folder to keep some tables from (see --keep; default: none)",
    )
    score.add_argument(
        "--keep",
        default=None,
        metavar="TABLES",
        help="tables to copy from --from, comma-separated (default: material_class,pierce)",
    )
    score.set_defaults(handler=score_command)


def features_command(args: argparse.Namespace) -> int:
    """Write the ESF descriptor of every ``.ply`` cloud in a folder, in PCL's table layout."""
    from toolsmith.perception.errors import PerceptionError
    from toolsmith.perception.io.esf_csv import write_features_csv
    from toolsmith.worlds.files import check_output_file

    out = Path(args.out)
    check_output_file(out, "--out")
    if not out.parent.is_dir():
        raise PerceptionError(f"--out: {out.parent}: no such folder")
    rows = write_features_csv(Path(args.clouds), out, seed=args.seed)
    print(f"wrote {out}: {len(rows)} clouds x 640 ESF values (seed {args.seed})")
    return 0


def train_command(args: argparse.Namespace) -> int:
    """Train every perception model (shape and material) and write them with a manifest."""
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TaskID,
        TimeElapsedColumn,
    )

    from toolsmith.perception.training import train_perception
    from toolsmith.worlds.files import check_output_folder

    out = Path(args.out) if args.out else DEFAULT_MODELS_DIR
    check_output_folder(out, "--out")
    err = Console(stderr=True)
    columns = (
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
    )
    with Progress(*columns, console=err) as progress:
        bars: dict[str, TaskID] = {}

        def report(stage: str, done: int, total: int) -> None:
            if stage not in bars:
                bars[stage] = progress.add_task(stage, total=total)
            progress.update(bars[stage], completed=done, total=total)

        trained = train_perception(out, args.config, seed=args.seed, progress=report)
    total = (trained.manifest.seconds or {}).get("total", 0.0)
    print(f"wrote {out}: shape model {trained.chosen!r} chosen, manifest.json ({total:.0f} s)")
    return 0


def score_command(args: argparse.Namespace) -> int:
    """Score real clouds and spectra into the authors' five tables (shape, material, ...)."""
    from toolsmith.executive.live_scores import mean_spectra, score_objects
    from toolsmith.perception.io.score_tables import TABLE_FILES, read_magnets, write_score_tables
    from toolsmith.worlds.files import check_output_folder

    check_output_folder(Path(args.out), "--out")
    clouds = _read_clouds(Path(args.clouds))
    spectra = mean_spectra(Path(args.spectra))
    _check_coverage(sorted(clouds), sorted(spectra), args.clouds, args.spectra)
    magnets = read_magnets(Path(args.magnets), sorted(clouds)) if args.magnets else {}
    keep = [t if t.endswith(".csv") else f"{t}.csv" for t in _split(args.keep)]
    if args.keep_from is None and keep:
        keep = []
    if args.keep_from is not None and not keep:
        keep = ["material_class.csv", "pierce.csv"]
    computed = [t for t in TABLE_FILES if t not in keep]
    scores = score_objects(clouds, spectra, magnets, Path(args.models or DEFAULT_MODELS_DIR))
    keep_from = Path(args.keep_from) if args.keep_from else None
    written = write_score_tables(Path(args.out), scores, keep_from, keep)
    print(f"wrote {len(written)} tables for {len(scores)} objects into {args.out}")
    print(f"  from perception: {', '.join(computed)}")
    if keep:
        print(f"  kept from {keep_from}: {', '.join(keep)}")
    if not args.magnets:
        print("  magnets.csv: no --magnets given, every object has 0 magnets")
    return 0


def _split(text: str | None) -> list[str]:
    """Comma-separated names, without blanks."""
    return [part.strip() for part in (text or "").split(",") if part.strip()]


def _read_clouds(folder: Path) -> dict[str, NDArray[np.float64]]:
    """Object name (file stem) -> (N, 3) points of every ``.ply`` in ``folder``."""
    from toolsmith.perception.errors import PerceptionError
    from toolsmith.perception.io.scan import read_scan

    if not folder.is_dir():
        raise PerceptionError(f"--clouds: {folder}: not a folder")
    files = sorted(p for p in folder.glob("*.ply") if p.is_file())
    if not files:
        raise PerceptionError(f"--clouds: {folder}: no .ply files")
    import numpy as np

    return {path.stem: np.asarray(read_scan(path).points) for path in files}


def _check_coverage(clouds: list[str], spectra: list[str], cloud_dir: str, csv: str) -> None:
    """Every object needs both a cloud and a spectrum; name those that lack one."""
    from toolsmith.perception.errors import PerceptionError

    no_spectrum = [n for n in clouds if n not in spectra]
    no_cloud = [n for n in spectra if n not in clouds]
    problems = []
    if no_spectrum:
        problems.append(f"no spectrum in {csv} for {', '.join(no_spectrum)}")
    if no_cloud:
        problems.append(f"no cloud in {cloud_dir} for {', '.join(no_cloud)}")
    if problems:
        raise PerceptionError("; ".join(problems))
