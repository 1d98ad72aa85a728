"""The ``toolsmith`` command line: argument parsing only; the work is in :mod:`executive.cli.plan`.

Heavy libraries are imported by the command that needs them, so ``toolsmith plan`` starts fast.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from toolsmith.worlds.numerics import pin_blas_kernels

# The registries' names, spelled out so that starting the CLI imports no planner module;
# tests/executive/test_cli_names.py checks them against the registries.
SEARCH_NAMES = ("astar", "wastar", "gbfs", "ehc", "ucs")
HEURISTIC_NAMES = ("blind", "hmax", "hadd", "ff", "lmcount", "lmcut")
CONFIG_NAMES = ("fs+h", "h", "fs", "ucs", "wastar+ff", "ehc+ff", "fs+lmcut")

DESCRIPTION = """\
toolsmith: a robot executive that improvises missing tools with Feature Guided Search (FGS).

Exit codes: 0 success, 1 the task could not be done (no plan, no construction left),
2 bad input (the message names the file, line or field)."""


def _plan_parser(commands: argparse._SubParsersAction) -> None:
    """Add ``toolsmith plan``."""
    p = commands.add_parser(
        "plan",
        help="plan a PDDL task with FGS and print the validated plan",
        description="Parse, ground and search a PDDL task; print the plan (validated by replay) "
        "and search statistics. With no DOMAIN/PROBLEM it plans the embedded default: a "
        "fried-eggs task whose spatula must be built from ten objects, scored by a shipped "
        "example table.",
        epilog="example: toolsmith plan ../shared/data/robogyver/pddl/cooking/domain.pddl "
        "../shared/data/robogyver/pddl/cooking/flip/task01.pddl "
        "--scores ../shared/data/robogyver/scores --set ../shared/data/examples/flip_example.json",
    )
    p.add_argument("domain", nargs="?", help="domain file (default: the embedded cooking domain)")
    p.add_argument("problem", nargs="?", help="problem file (default: the embedded eggs task)")
    p.add_argument("--search", choices=SEARCH_NAMES, default="astar", help="search (default astar)")
    p.add_argument(
        "--heuristic",
        choices=HEURISTIC_NAMES,
        default="lmcount",
        help="heuristic (default lmcount; ucs ignores it)",
    )
    p.add_argument("--weight", type=float, default=5.0, help="weight w of wastar (default 5)")
    p.add_argument(
        "--scores",
        metavar="DIR",
        help="score tables (shape.csv, material_class.csv, pierce.csv, grasp.csv, "
        "magnets.csv) for the feature score",
    )
    p.add_argument(
        "--set",
        metavar="MANIFEST",
        dest="scene_set",
        help="scene-set manifest binding obj0..obj9 to real objects",
    )
    p.add_argument("--no-phi", action="store_true", help="plain planning, no feature score")
    p.add_argument(
        "--no-escalate",
        action="store_true",
        help="never drop trust in the sensors (no search of rejected constructions)",
    )
    p.add_argument(
        "--time-limit",
        type=float,
        default=None,
        metavar="S",
        help="wall-clock limit of the search in seconds",
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def _bench_parser(commands: argparse._SubParsersAction) -> None:
    """Add ``toolsmith bench real`` and ``toolsmith bench sets``."""
    bench = commands.add_parser(
        "bench",
        help="benchmarks on recorded data",
        description="Benchmarks that reproduce the paper's tables.",
    )
    sub = bench.add_subparsers(dest="bench_command", metavar="{real,sets,sim}", required=True)
    _bench_sim_parser(sub)
    real = sub.add_parser(
        "real",
        help="run scene sets with an oracle, replanning after each failed construction",
        description="Run every scene-set manifest under --sets (recursively) for every config; "
        "an oracle accepts only the manifest's truth, and the planner replans until success, "
        "exhaustion or the budget. Prints the paper's Table 1 (per domain) and Table 3 (per "
        "tool, trusted vs escalated) and writes every case to --out.",
        epilog="configs: " + ", ".join(CONFIG_NAMES) + ". example: toolsmith bench real --sets "
        "sets/ --pddl ../shared/data/robogyver/pddl --scores ../shared/data/robogyver/scores "
        "--config fs+h,h --jobs 2 --out results.json",
    )
    real.add_argument("--sets", required=True, metavar="DIR", help="folder of *.json manifests")
    real.add_argument(
        "--pddl",
        required=True,
        metavar="DIR",
        help="folder with <domain>/domain.pddl and <domain>/<tool>/task01.pddl",
    )
    real.add_argument("--scores", required=True, metavar="DIR", help="score-table folder")
    real.add_argument(
        "--config", default="fs+h", metavar="CONFIGS", help="comma-separated configs (default fs+h)"
    )
    real.add_argument(
        "--budget", type=int, default=None, metavar="N", help="stop a case after N failed attempts"
    )
    real.add_argument(
        "--no-escalate", action="store_true", help="keep trust (the paper's trust columns)"
    )
    real.add_argument("--jobs", type=int, default=1, metavar="N", help="worker processes")
    real.add_argument(
        "--time-limit",
        type=float,
        default=120.0,
        metavar="S",
        help="per-search wall-clock limit (default 120 s)",
    )
    real.add_argument("--out", required=True, metavar="FILE.json", help="results file")
    sets = sub.add_parser(
        "sets",
        help="generate scene-set manifests from a score table",
        description="Draw cases from the objects of a score table: per tool, a working "
        "construction among the attachable pairs plus distractors, shuffled (seeded).",
        epilog="example: toolsmith bench sets --scores ../shared/data/robogyver/scores "
        "--out sets/ --per-tool 10 --seed 0",
    )
    sets.add_argument("--scores", required=True, metavar="DIR", help="score-table folder")
    sets.add_argument("--out", required=True, metavar="DIR", help="folder to write into")
    sets.add_argument("--per-tool", type=int, default=10, metavar="N", help="cases per tool")
    sets.add_argument("--seed", type=int, default=0, help="random seed (default 0)")


def _bench_sim_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``toolsmith bench sim``."""
    sim = sub.add_parser(
        "sim",
        help="run a scenario suite end to end with the executive, every scene x config",
        description="Run every accepted scene of a `toolsmith suite build` folder under every "
        "config with the executive (physics decides each attempt); the results file is saved "
        "after every case and an interrupted run resumes from it.",
        epilog="configs: " + ", ".join(CONFIG_NAMES) + ". example: toolsmith bench sim --suite "
        "suites/paper-sim --config fs+h,ucs --jobs 2 --out results/sim.json",
    )
    sim.add_argument("--suite", required=True, metavar="DIR", help="suite folder (manifest.json)")
    sim.add_argument(
        "--config", default="fs+h", metavar="CONFIGS", help="comma-separated configs (default fs+h)"
    )
    sim.add_argument("--jobs", type=int, default=1, metavar="N", help="worker processes")
    sim.add_argument(
        "--per-tool",
        type=int,
        default=None,
        metavar="N",
        help="only the first N accepted scenes of each tool (default all)",
    )
    sim.add_argument(
        "--budget", type=int, default=None, metavar="N", help="stop a case after N failed attempts"
    )
    sim.add_argument(
        "--no-escalate",
        action="store_true",
        help="keep trusting the sensors (the paper's trusted columns, Table 3)",
    )
    sim.add_argument(
        "--models", default=None, metavar="DIR", help="trained models (default perception/models)"
    )
    sim.add_argument(
        "--backend",
        default="local",
        choices=("local", "ray"),
        help="local process pool (default), or ray: Ray tasks on the cluster at RAY_ADDRESS, "
        "else on a local Ray with --jobs CPUs",
    )
    sim.add_argument("--out", required=True, metavar="FILE.json", help="results file (resumed)")


def _world_parsers(commands: argparse._SubParsersAction) -> None:
    """Add ``toolsmith scenarios``, ``snapshot`` and ``try``."""
    commands.add_parser(
        "scenarios",
        help="list the built-in simulated scenarios",
        description="List the built-in scenarios: name, domain, task and number of candidate "
        "objects; the default one is marked.",
    )
    snapshot = commands.add_parser(
        "snapshot",
        help="save the camera's RGB and depth views of a scenario as a PNG",
        description="Build the scenario's world and save the fixed RGB-D camera's colour and "
        "depth images side by side (and with --overview a wide view of the whole scene).",
        epilog="example: toolsmith snapshot cooking-flip-eggs --out eggs.png --overview",
    )
    snapshot.add_argument("scenario", metavar="SCENARIO", help="built-in name or scenario file")
    snapshot.add_argument("--out", required=True, metavar="FILE.png", help="image to write")
    snapshot.add_argument("--overview", action="store_true", help="add a wide view of the scene")
    attempt = commands.add_parser(
        "try",
        help="make the arm join two objects into a tool and use it on the scenario's task",
        description="Build the scenario's world; the Panda grasps HANDLE, attaches ACTION_PART "
        "to it (pierce, grasp or magnets, as the handle allows) and uses the tool on the "
        "scenario's task. Prints each step's outcome with what was measured. Exit code 0 when "
        "the tool worked, 1 when the join or the use failed, 2 on bad input.",
        epilog="example: toolsmith try woodworking-hit-nail metal_square wood_long_endPoint",
    )
    attempt.add_argument("scenario", metavar="SCENARIO", help="built-in name or scenario file")
    attempt.add_argument("action_part", metavar="ACTION_PART", help="object that does the work")
    attempt.add_argument("handle", metavar="HANDLE", help="object the arm holds")
    attempt.add_argument("--gui", action="store_true", help="watch in PyBullet's GUI (real time)")
    attempt.add_argument(
        "--seed", type=int, default=None, metavar="N", help="world seed (default the scenario's)"
    )
    attempt.add_argument(
        "--use",
        metavar="ACTION",
        default=None,
        help="tool-use action to build and use the tool for; needed when the scenario's task "
        "allows two (fasten: hit or screw, cook: flip or scoop, clean: rake or squeegee)",
    )


def _perception_parsers(commands: argparse._SubParsersAction) -> None:
    """Add ``toolsmith features``, ``score`` and ``train``."""
    features = commands.add_parser(
        "features",
        help="write the ESF shape descriptor of every .ply cloud in a folder",
        description="Read every .ply point cloud (ASCII or binary) in DIR and write one row per "
        "cloud with its 640-value Ensemble of Shape Functions descriptor, in the layout of PCL's "
        "ESFEstimation tables (Name = file name, then Feature1..Feature640).",
        epilog="example: toolsmith features --clouds ../shared/data/real_scans --out esf.csv",
    )
    features.add_argument("--clouds", required=True, metavar="DIR", help="folder of .ply files")
    features.add_argument("--out", required=True, metavar="FILE.csv", help="table to write")
    features.add_argument("--seed", type=int, default=0, help="sampling seed (default 0)")
    score = commands.add_parser(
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
    )
    score.add_argument("--clouds", required=True, metavar="DIR", help="folder of .ply clouds")
    score.add_argument("--spectra", required=True, metavar="CSV", help="SCiO export")
    score.add_argument("--magnets", default=None, metavar="CSV", help="Name,magnets table")
    score.add_argument("--out", required=True, metavar="DIR", help="score folder to write")
    score.add_argument(
        "--models", default=None, metavar="DIR", help="trained models (default perception/models)"
    )
    score.add_argument(
        "--from",
        dest="keep_from",
        default=None,
        metavar="DIR",
        help="another score folder to keep some tables from (see --keep)",
    )
    score.add_argument(
        "--keep",
        default=None,
        metavar="TABLES",
        help="tables to copy from --from, comma-separated (default material_class,pierce)",
    )
    train = commands.add_parser(
        "train",
        help="train the perception models (shape and material) from generated data",
        description="Generate synthetic partial point clouds of procedural parts and "
        "distractors, train the ESF + MLP and PointNet shape models, keep the better one on "
        "held-out unseen shapes, train the material and pierceability classifier on the real "
        "SCiO spectra and the world's spectrum model, and write the models with manifest.json "
        "(data version, seed, config, metrics, seconds). 'default' takes about ten minutes on "
        "two CPU cores; 'fast' seconds (small models for tests).",
        epilog="example: toolsmith train --config fast --out /tmp/models",
    )
    train.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="folder to write (default perception/models, which score and run read)",
    )
    train.add_argument("--config", default="default", choices=("default", "fast"))
    train.add_argument("--seed", type=int, default=0, help="seed of data and weights (default 0)")


def _replay_parser(commands: argparse._SubParsersAction) -> None:
    """Add ``toolsmith replay``."""
    replay = commands.add_parser(
        "replay",
        help="tell a run's story from its trace and draw the tree at a tick",
        description="Read a trace written by `toolsmith run --trace FILE` and tell the run: "
        "scenario, perception, each plan and construction attempt with its score, outcome and "
        "measurements, replans, escalation and the final summary, followed by the tree at the "
        "last tick. Incomplete and aborted runs are marked. With --tick N only the tree at "
        "tick N is drawn; --dot prints it as Graphviz dot instead. Exit code 0 when the trace "
        "was read (whatever the run's outcome), 2 on an unreadable trace or a tick outside it.",
        epilog="example: toolsmith replay run.jsonl --tick 40 --dot | dot -Tpng -o tick40.png",
    )
    replay.add_argument("trace", metavar="TRACE", help="a JSONL trace file")
    replay.add_argument(
        "--tick", type=int, default=None, metavar="N", help="draw the tree as it was at tick N"
    )
    replay.add_argument(
        "--dot", action="store_true", help="print the tree as Graphviz dot text, no story"
    )


def _report_parser(commands: argparse._SubParsersAction) -> None:
    """Add ``toolsmith report``."""
    report = commands.add_parser(
        "report",
        help="write benchmark results JSON files as a Markdown report with tables and PNG plots",
        description="Read one or more results files written by `toolsmith bench real` or `bench "
        "sim` and write a Markdown report: overall successes and means, the paper's Table 1 "
        "(mean failed attempts and nodes expanded per config and domain/tool), Table 2 "
        "(wastar+ff, ehc+ff), Table 3 (trusted vs escalated successes) and adaptability (right "
        "tool built, right first tool) when the data has them, the success rate within a budget "
        "of k failed attempts, and three PNG plots written beside the report (<out "
        "stem>_failed_attempts.png, _success_budget.png, _nodes_expanded.png). With several "
        "files: a headline (per file and config: successes, mean failed attempts), then one "
        "section per file titled by its suite (options.suite, else the file stem), with the "
        "paper's figures quoted beside paper-sim's and adapt-sim's, and PNGs named <out "
        "stem>_<suite>_<plot>.png. Every file is checked before anything is written. Exit code "
        "0 when written, 2 on a missing or malformed results file.",
        epilog="examples: toolsmith report benchmarks/results/real_12_sets_all_configs.json "
        "--out docs/real_benchmark.md; toolsmith report benchmarks/results/sim_paper.json "
        "benchmarks/results/sim_faults.json benchmarks/results/sim_adapt.json --out "
        "docs/results.md",
    )
    report.add_argument(
        "results", metavar="FILE.json", nargs="+", help="results files of benchmark runs"
    )
    report.add_argument(
        "--out",
        default="docs/results.md",
        metavar="FILE.md",
        help="report to write; the plots go beside it (default docs/results.md)",
    )


def _count(text: str) -> int:
    """An argparse type: a whole number >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {value}")
    return value


def _seconds(text: str) -> float:
    """An argparse type: a positive number of seconds."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds > 0, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected seconds > 0, got {text}")
    return value


def _run_parsers(commands: argparse._SubParsersAction) -> None:
    """Add ``toolsmith run`` and ``toolsmith tree``."""
    run = commands.add_parser(
        "run",
        help="perceive, plan with FGS, build the tool, use it, repair the plan after failures",
        description="Run a simulated scenario from the table to a finished task: perceive the "
        "objects (camera, then a spectrometer scan of each), score them with the trained "
        "perception models, plan with Feature Guided Search, build the top construction with "
        "the arm, use it on the task and, after each failure, release the parts, go home and "
        "replan without the failed pair (escalating to shape scores alone when the trusted "
        "candidates run out). A live view shows the running behaviour, the plan and the "
        "attempts; a summary ends the run. Every run writes a JSONL trace (default "
        "traces/<scenario>-<seed>.jsonl) and a .summary.json beside it. Exit code 0 when the "
        "task was done, 1 when it could not be (no candidate left, budget spent, aborted), "
        "2 on bad input.",
        epilog="example: toolsmith run woodworking-hit-nail --budget 3 --trace hit.jsonl",
    )
    run.add_argument(
        "scenario",
        nargs="?",
        metavar="SCENARIO",
        help="built-in name or scenario file (default cooking-flip-eggs)",
    )
    run.add_argument(
        "--seed", type=int, default=None, metavar="N", help="world seed (default the scenario's)"
    )
    run.add_argument("--gui", action="store_true", help="watch in PyBullet's GUI (real time)")
    run.add_argument(
        "--budget",
        type=_count,
        default=None,
        metavar="N",
        help="stop after N failed attempts, vetoes included (default: no limit)",
    )
    run.add_argument(
        "--timeout",
        type=_seconds,
        default=900.0,
        metavar="S",
        help="stop the run after S seconds of wall time, stopping motion smoothly (default 900)",
    )
    run.add_argument(
        "--action-timeout",
        type=_seconds,
        default=120.0,
        metavar="S",
        help="cancel a join or use after S simulated seconds (default 120)",
    )
    run.add_argument(
        "--trace",
        default=None,
        metavar="FILE",
        help="trace file (default traces/<scenario>-<seed>.jsonl)",
    )
    run.add_argument(
        "--operator",
        nargs="?",
        const="",
        default=None,
        metavar="FILE",
        help="review each construction: interactively, or from a decision script FILE "
        "(approve, veto, edit PART HANDLE, abort, abort-after N, otherwise ...)",
    )
    run.add_argument(
        "--models",
        default=None,
        metavar="DIR",
        help="trained perception models (default perception/models, from toolsmith train)",
    )
    tree = commands.add_parser(
        "tree",
        help="draw the executive's behaviour tree (no simulator)",
        description="Print the run tree as ASCII art (default) or Graphviz dot. With a "
        "scenario, the plan slot holds the plan that builds its intended construction.",
        epilog="example: toolsmith tree cooking-flip-eggs --dot | dot -Tpng -o tree.png",
    )
    tree.add_argument("scenario", nargs="?", metavar="SCENARIO", help="built-in name or file")
    style = tree.add_mutually_exclusive_group()
    style.add_argument("--dot", action="store_true", help="Graphviz dot text")
    style.add_argument("--ascii", action="store_true", help="ASCII art (the default)")
    tree.add_argument("--out", default=None, metavar="FILE", help="write to FILE instead")


def _suite_parser(commands: argparse._SubParsersAction) -> None:
    """Add ``toolsmith suite build``, ``faults`` and ``verify``."""
    suite = commands.add_parser(
        "suite", help="generate physics-verified scenario suites", description="Scenario suites."
    )
    sub = suite.add_subparsers(dest="suite_command", metavar="SUITE_COMMAND", required=True)
    build = sub.add_parser(
        "build",
        help="draw scenes and verify them by physics",
        description="Draw seeded scenes of candidate objects for each tool (paper-sim) or "
        "adaptability task (adapt-sim: fasten, cook, clean, each allowing two tools) and keep a "
        "scene only when physics says exactly its designated pair joins and works (every other "
        "attachable ordered pair is joined and used too, as every tool the task allows). Writes "
        "one scenario JSON and one verification JSON per scene, a .rejected.json for a scene no "
        "draw was accepted for, and a manifest; scenes already written (or given up with as "
        "many attempts) are skipped. Exit code 0 when every scene was accepted, 1 when some was "
        "not, 2 on bad input.",
        epilog="example: toolsmith suite build --suite paper-sim --per-tool 1 --tools hit,flip "
        "--jobs 2 --out suites/paper-sim; toolsmith suite build --suite adapt-sim --tools fasten "
        "--jobs 2 --out suites/adapt-sim",
    )
    build.add_argument("--suite", default="paper-sim", metavar="NAME",
                       help="suite to build: paper-sim or adapt-sim")  # fmt: skip
    build.add_argument("--per-tool", type=int, default=None, metavar="N",
                       help="scenes per tool (default the suite's)")  # fmt: skip
    build.add_argument("--tools", default=None, metavar="T,T",
                       help="tools, or adapt-sim's tasks (default all)")  # fmt: skip
    build.add_argument("--seed", type=int, default=0, metavar="S", help="suite seed")
    build.add_argument("--jobs", type=int, default=1, metavar="N", help="worker processes")
    build.add_argument("--max-attempts", type=int, default=8, metavar="N",
                       help="draws per scene before giving it up")  # fmt: skip
    build.add_argument("--out", required=True, metavar="DIR", help="folder to write")
    faults = sub.add_parser(
        "faults",
        help="derive a failure-injection suite whose sensors lie about the designated pair",
        description="Copy every accepted scene of a `toolsmith suite build` folder with sensor "
        "faults that make its designated pair rejected while the sensors are trusted: a "
        "magnetic pair's handle gets its magnets undeclared, any other pair's action part a "
        "lying spectrum of a material its tool cannot use. Each fault is checked by "
        "perceiving and scoring the faulted scene (no join or use): the pair's trusted score "
        "must be -inf and its trust = false score finite, else the next fault is tried. The "
        "physics verification is the source scene's. Exit code 0 when every scene was "
        "accepted, 1 when some was not, 2 on bad input.",
        epilog="example: toolsmith suite faults --from suites/paper-sim --out suites/faults-sim",
    )
    faults.add_argument("--from", dest="source", required=True, metavar="DIR",
                        help="a built suite folder (manifest.json)")  # fmt: skip
    faults.add_argument("--out", required=True, metavar="DIR", help="folder to write")
    faults.add_argument("--models", default=None, metavar="DIR",
                        help="trained perception models (default perception/models)")  # fmt: skip
    verify = sub.add_parser(
        "verify",
        help="verify a built suite's scenes again by physics and report what changed",
        description="Run every accepted scene's physics verification again (the designated "
        "pair, then every other attachable pair, each in a fresh world, after checking that the "
        "camera sees the designated parts) and compare each pair's "
        "outcome with the stored one: after a change to the skills or the physics, this says "
        "whether the suite's ground truth still holds. Writes a report (default "
        "SUITE/reverification.json). With --update, kept scenes get the new verification and "
        "scenes no longer accepted are moved aside (<name>.stale.json) so that `toolsmith suite "
        "build` draws them again. Exit code 0 when every scene is still accepted, 1 when some "
        "is not, 2 on bad input.",
        epilog="example: toolsmith suite verify worlds/data/suites/paper-sim --jobs 2 --update",
    )
    verify.add_argument("suite", metavar="SUITE", help="a built suite folder (manifest.json)")
    verify.add_argument("--jobs", type=int, default=1, metavar="N", help="worker processes")
    verify.add_argument("--scenes", default=None, metavar="NAME,NAME",
                        help="only these scenes (default every accepted scene)")  # fmt: skip
    verify.add_argument("--update", action="store_true",
                        help="rewrite kept verifications; move rejected scenes aside")  # fmt: skip
    verify.add_argument("--out", default=None, metavar="FILE",
                        help="report file (default SUITE/reverification.json)")  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    """Return the parser of every ``toolsmith`` command."""
    parser = argparse.ArgumentParser(
        prog="toolsmith",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    _plan_parser(commands)
    _bench_parser(commands)
    _world_parsers(commands)
    _perception_parsers(commands)
    _replay_parser(commands)
    _report_parser(commands)
    _run_parsers(commands)
    _suite_parser(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``toolsmith`` command line and return its exit code."""
    # The process set-up, once, before anything imports numpy (see worlds.numerics).
    pin_blas_kernels()
    args = build_parser().parse_args(argv)
    from toolsmith.executive.cli.plan import run_command

    return run_command(args)


if __name__ == "__main__":
    sys.exit(main())
