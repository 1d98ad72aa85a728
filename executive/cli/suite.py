"""``toolsmith suite build``, ``faults`` and ``verify``: physics-verified scenario suites.

The work is :mod:`executive.lab` (``suite_build``, ``suite_faults``, ``suite_verify``), imported
when a command runs (they need the simulator); here are the parsers, the progress lines, the
summary line and the exit codes.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Collection
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

from toolsmith.executive.cli.bench import BACKENDS, check_backend
from toolsmith.executive.cli.options import (
    Subcommands,
    add_command,
    jobs_option,
    models_option,
    out_option,
    seed_option,
)
from toolsmith.executive.errors import ExecutiveError

if TYPE_CHECKING:
    from rich.progress import Progress, TaskID

    from toolsmith.executive.lab.suite_build import BuildConfig
    from toolsmith.executive.lab.suite_manifest import SuiteManifest
    from toolsmith.worlds.suites import SuiteSpec


class _SceneEvent(Protocol):
    """What the suite builders report: a kind, the scene and words for people."""

    @property
    def kind(self) -> str: ...

    @property
    def scene(self) -> str: ...

    @property
    def detail(self) -> str: ...


def register(commands: Subcommands) -> None:
    """Add ``toolsmith suite`` with ``build``, ``faults`` and ``verify``.

    Args:
        commands: The top-level subparsers.
    """
    suite = add_command(
        commands,
        "suite",
        help="generate physics-verified scenario suites",
        description="Scenario suites.",
    )
    sub = suite.add_subparsers(dest="suite_command", metavar="SUITE_COMMAND", required=True)
    _build_parser(sub)
    _faults_parser(sub)
    _verify_parser(sub)


def _build_parser(sub: Subcommands) -> None:
    """Add ``toolsmith suite build``."""
    build = add_command(
        sub,
        "build",
        help="draw scenes and find their truth by physics",
        description="Draw seeded scenes for each tool (paper-sim) or adaptability task "
        "(adapt-sim: fasten, cook, clean, each allowing two tools): ten objects, three of them "
        "test-only foreign meshes (YCB, pybullet_data), placed uniformly over the reachable "
        "table, the props drawn near their places. Every ordered pair the attachment rules "
        "allow is joined and used, as every tool the task allows, in 3 perturbed copies of the "
        "scene (1 cm, 10 degrees); a pair works when it succeeds in 2 of 3. A scene is kept "
        "when some pair works (its truth is every working pair) and redrawn only when none "
        "does. Records the code version, the props' thresholds and the skills' parameters in "
        "parameters.json first and refuses to resume when they changed. Writes per scene its "
        "scenario, its copies, a verification JSON (every trial, its outcome and cause), a "
        ".rejected.json of the draws rejected, and a manifest; scenes already written are "
        "skipped. Exit code 0 when every scene was accepted, 1 when some was not, 2 on bad "
        "input.",
        epilog="example: toolsmith suite build --suite paper-sim --per-tool 1 --tools hit,flip "
        "--jobs 2 --out suites/paper-sim; toolsmith suite build --suite adapt-sim --tools fasten "
        "--jobs 2 --out suites/adapt-sim",
        parents=[
            seed_option(0, "suite seed", metavar="S"),
            jobs_option(),
            out_option("DIR", "folder to write"),
        ],
    )
    build.add_argument("--suite", default="paper-sim", metavar="NAME",
                       help="suite to build: paper-sim or adapt-sim")  # fmt: skip
    build.add_argument("--per-tool", type=int, default=None, metavar="N",
                       help="scenes per tool (default: the suite's)")  # fmt: skip
    build.add_argument("--tools", default=None, metavar="T,T",
                       help="tools, or adapt-sim's tasks (default: all)")  # fmt: skip
    build.add_argument("--max-attempts", type=int, default=60, metavar="N",
                       help="draws per scene before giving it up")  # fmt: skip
    build.add_argument(
        "--backend",
        default="local",
        choices=BACKENDS,
        help="local: a process pool for the pairs; ray: each pair a Ray task on the cluster at "
        "RAY_ADDRESS, else on a local Ray with --jobs CPUs (needs the extra: pip install "
        "'toolsmith[ray]')",
    )
    build.set_defaults(handler=suite_build_command)


def _faults_parser(sub: Subcommands) -> None:
    """Add ``toolsmith suite faults``."""
    faults = add_command(
        sub,
        "faults",
        help="derive a failure-injection suite whose sensors lie about the working pairs",
        description="Copy every accepted scene of a `toolsmith suite build` folder (and its "
        "perturbed copies) with sensor faults that make every pair that succeeded in any of "
        "its trials (the working pairs, and those that worked in 1 of 3; a retired suite's "
        "designated pair) rejected while the sensors are trusted, one pair after another: a "
        "magnetic pair's handle gets its magnets undeclared, any other pair's action part a "
        "lying spectrum of a material its tool cannot use. Each fault is checked by "
        "perceiving and scoring every faulted copy that bench sim runs (no join or use): the "
        "pair's trusted score must be -inf and its trust = false score finite in each, else "
        "the next fault is tried. The physics truth is the source scene's. Exit code 0 when "
        "every scene was accepted, 1 when some was not, 2 on bad input.",
        epilog="example: toolsmith suite faults --from worlds/data/suites/paper-sim "
        "--out suites/faults-sim",
        parents=[out_option("DIR", "folder to write"), models_option()],
    )
    faults.add_argument("--from", dest="source", required=True, metavar="DIR",
                        help="a built suite folder (manifest.json)")  # fmt: skip
    faults.set_defaults(handler=suite_faults_command)


def _verify_parser(sub: Subcommands) -> None:
    """Add ``toolsmith suite verify``."""
    verify = add_command(
        sub,
        "verify",
        help="verify a built suite's scenes again by physics and report what changed",
        description="Run every accepted scene's trials again (every attachable pair as every "
        "tool of the task, each in a fresh world, in each perturbed copy the truth was decided "
        "over; a retired fixed-pair suite's scene in its own file) and compare each trial's "
        "outcome with the stored one: after a change to the skills or the physics, this says "
        "whether the suite's truth still holds. Writes a report (default "
        "SUITE/reverification.json). With --update, kept scenes get the new verification and "
        "scenes no longer accepted are moved aside (<name>.stale.json) so that `toolsmith suite "
        "build` draws them again; a suite built under other parameters (its parameters.json) "
        "is updated only with --new-parameters, for the whole suite, which records this "
        "code's parameters and keeps the old ones in the file's history; a fault suite is "
        "derived again instead. Exit code 0 when every scene is still accepted, 1 when some "
        "is not, 2 on bad input.",
        epilog="example: toolsmith suite verify worlds/data/suites/paper-sim --jobs 2 "
        "(checks the stored truth; --update rewrites it, under the same parameters only)",
        parents=[
            jobs_option(),
            out_option("FILE", "report file (default: SUITE/reverification.json)", required=False),
        ],
    )
    verify.add_argument("suite", metavar="SUITE", help="a built suite folder (manifest.json)")
    verify.add_argument("--scenes", default=None, metavar="NAME,NAME",
                        help="only these scenes (default: every accepted scene)")  # fmt: skip
    verify.add_argument("--update", action="store_true",
                        help="rewrite kept verifications; move rejected scenes aside (refused "
                             "when parameters.json records other parameters)")  # fmt: skip
    verify.add_argument("--new-parameters", action="store_true",
                        help="with --update: verify the whole suite under this code although it "
                             "was built with other parameters, and record this code's in "
                             "parameters.json (the old ones in its history)")  # fmt: skip
    verify.set_defaults(handler=suite_verify_command)


def suite_build_command(args: argparse.Namespace) -> int:
    """Build the suite into ``--out``, showing a progress bar with the time left.

    Returns:
        0 when every scene was accepted, 1 when some scene found no accepted draw.

    Raises:
        ExecutiveError: On bad arguments, or ``--out`` holds another suite (the option is named).
        ScenarioError: On an unknown suite or tool (the valid names are listed).
    """
    from rich.console import Console

    from toolsmith.executive.lab.progress import progress_bar
    from toolsmith.executive.lab.suite_build import build_suite, check_build_folder
    from toolsmith.worlds.suites import get_suite

    config = _config(args, get_suite(args.suite))
    check_build_folder(config)  # before the progress bar
    with progress_bar(Console(stderr=True)) as progress:
        bar = progress.add_task("scenes", total=len(config.tools) * config.per_tool)
        on_event = _on_scene_event(progress, bar, ("pair",), ("scene", "skipped", "failed"))
        manifest = build_suite(config, on_event)
    return _accepted_summary(manifest, config.out)


def suite_faults_command(args: argparse.Namespace) -> int:
    """Write the faulted copy of the ``--from`` suite into ``--out``, one line per scene.

    Returns:
        0 when every scene's designated pair was made trusted-rejected, 1 when some was not.

    Raises:
        ExecutiveError: No source manifest, or ``--out`` holds another suite.
        FileAccessError: ``--out`` cannot be written into (checked before any scene is tried).
        PerceptionError: The perception models are missing (the message says how to train).
    """
    from rich.console import Console

    from toolsmith.executive.lab.progress import progress_bar
    from toolsmith.executive.lab.suite_faults import FAULTS_SUITE, build_fault_suite, read_source
    from toolsmith.executive.lab.suite_manifest import check_suite_folder
    from toolsmith.executive.live_scores import load_components
    from toolsmith.perception.model_folder import DEFAULT_MODELS_DIR
    from toolsmith.worlds.files import check_output_folder

    source, out = Path(args.source), Path(args.out)
    check_output_folder(out, "--out")
    held, scenes = read_source(source)
    check_suite_folder(out, FAULTS_SUITE, source_suite=held.name_or(source))
    components = load_components(Path(args.models) if args.models else DEFAULT_MODELS_DIR)
    with progress_bar(Console(stderr=True)) as progress:
        bar = progress.add_task("scenes", total=len(scenes))
        on_event = _on_scene_event(progress, bar, ("tried",), None, echo_described=True)
        manifest = build_fault_suite(source, out, components, on_event)
    return _accepted_summary(manifest, out)


def suite_verify_command(args: argparse.Namespace) -> int:
    """Verify the suite in SUITE again, print what changed and write the report.

    Returns:
        0 when every scene is still accepted, 1 when some is not.

    Raises:
        ExecutiveError: On bad arguments or a malformed suite (the option or file is named).
        FileAccessError: ``--out`` (or SUITE with ``--update``) cannot be written, checked first.
    """
    from rich.console import Console

    from toolsmith.executive.lab.json_files import write_json_atomic
    from toolsmith.executive.lab.progress import progress_bar
    from toolsmith.executive.lab.suite_manifest import read_suite_folder
    from toolsmith.executive.lab.suite_verify import reverify_suite
    from toolsmith.worlds.files import check_output_file, check_output_folder

    folder = Path(args.suite)
    out = Path(args.out) if args.out else folder / "reverification.json"
    check_output_file(out, "--out")
    if args.update and folder.is_dir():
        check_output_folder(folder, "--update: SUITE")  # kept scenes rewritten, rejected moved
    if not out.parent.is_dir():
        raise ExecutiveError(f"--out: {out.parent}: no such folder")
    read_suite_folder(folder, "SUITE", ())  # a bad manifest is one line, before the progress bar
    with progress_bar(Console(stderr=True)) as progress:
        bar = progress.add_task("scenes", total=None)
        on_event = _on_scene_event(progress, bar, ("pair",), None)
        only = frozenset(n.strip() for n in args.scenes.split(",")) if args.scenes else None
        # Saved after every scene (complete: false), so a Ctrl-C keeps the scenes verified.
        report = reverify_suite(folder, args.jobs, args.update, on_event, only,
                                lambda partial: write_json_atomic(out, partial),
                                args.new_parameters)  # fmt: skip
    write_json_atomic(out, report)
    total = len(report["scenes"])
    print(
        f"{report['kept']}/{total} scenes still accepted, {report['changed_pairs']} pair "
        f"outcomes changed, in {report['seconds']:.1f} s; wrote {out}"
    )
    if report["rejected"]:
        moved = " (moved aside as .stale.json; `toolsmith suite build` draws them again)"
        print(f"no longer accepted: {', '.join(report['rejected'])}{moved if args.update else ''}")
    return 0 if not report["rejected"] else 1


def _on_scene_event(
    progress: Progress,
    bar: TaskID,
    described: Collection[str],
    advancing: Collection[str] | None,
    *,
    echo_described: bool = False,
) -> Callable[[_SceneEvent], None]:
    """Return the progress callback of a suite command.

    Args:
        progress: The progress bar.
        bar: Its task.
        described: Kinds that only set the bar's description (the work in progress).
        advancing: Kinds that end a scene: the bar advances and ``scene: kind: detail`` is
            printed; None: every other kind. Any other kind prints ``scene: detail``.
        echo_described: Also print the described kinds (``scene: kind detail``).

    Returns:
        The callback.
    """

    def on_event(event: _SceneEvent) -> None:
        if event.kind in described:
            progress.update(bar, description=f"{event.scene}: {event.detail}")
            if echo_described:
                progress.console.print(f"{event.scene}: {event.kind} {event.detail}")
        elif advancing is None or event.kind in advancing:
            progress.advance(bar)
            progress.console.print(f"{event.scene}: {event.kind}: {event.detail}")
        else:
            progress.console.print(f"{event.scene}: {event.detail}")

    return on_event


def _accepted_summary(manifest: SuiteManifest, out: Path) -> int:
    """Print how many scenes were accepted and return the exit code (0: all, 1: not all)."""
    total = len(manifest.scenes)
    print(
        f"{manifest.accepted_count}/{total} scenes accepted in {manifest.seconds or 0.0:.1f} s; "
        f"wrote {out / 'manifest.json'}"
    )
    return 0 if manifest.accepted_count == total else 1


def _config(args: argparse.Namespace, suite: SuiteSpec) -> BuildConfig:
    """Check the arguments and return the build's configuration.

    Raises:
        ExecutiveError: An unknown tool, a count below 1, a negative seed, or ``--backend ray``
            without ray installed.
        FileAccessError: ``--out`` cannot be written into (checked before any scene is drawn).
    """
    from toolsmith.executive.lab.suite_build import BuildConfig

    check_backend(args.backend)
    tools = tuple(t.strip() for t in args.tools.split(",")) if args.tools else suite.tools
    unknown = [t for t in tools if t not in suite.tools]
    if unknown:
        raise ExecutiveError(
            f"--tools: unknown {', '.join(unknown)} (valid: {', '.join(suite.tools)})"
        )
    per_tool = suite.per_tool if args.per_tool is None else args.per_tool
    for option, value in (("--per-tool", per_tool), ("--max-attempts", args.max_attempts)):
        if value < 1:
            raise ExecutiveError(f"{option} must be >= 1, got {value}")
    if args.seed < 0:
        raise ExecutiveError(f"--seed must be >= 0, got {args.seed}")
    from toolsmith.worlds.files import check_output_folder

    out = Path(args.out)
    check_output_folder(out, "--out")
    return BuildConfig(suite, tools, per_tool, args.seed, out, args.jobs, args.max_attempts,
                       args.backend)  # fmt: skip
