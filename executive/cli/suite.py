"""``toolsmith suite build``: draw, physics-verify and write a scenario suite, with progress."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.progress import progress_bar
from toolsmith.executive.lab.suite_build import BuildConfig, BuildEvent, build_suite

if TYPE_CHECKING:
    from toolsmith.worlds.suites import SuiteSpec


def suite_build_command(args: argparse.Namespace) -> int:
    """Build the suite into ``--out``, showing a progress bar with the time left.

    Returns:
        0 when every scene was accepted, 1 when some scene found no accepted draw.

    Raises:
        ExecutiveError: On bad arguments (the option is named).
        ScenarioError: On an unknown suite or tool (the valid names are listed).
    """
    from rich.console import Console

    from toolsmith.worlds.suites import get_suite

    config = _config(args, get_suite(args.suite))
    err = Console(stderr=True)
    with progress_bar(err) as progress:
        bar = progress.add_task("scenes", total=len(config.tools) * config.per_tool)

        def on_event(event: BuildEvent) -> None:
            if event.kind == "pair":
                progress.update(bar, description=f"{event.scene}: {event.detail}")
            elif event.kind in ("scene", "skipped", "failed"):
                progress.advance(bar)
                progress.console.print(f"{event.scene}: {event.kind}: {event.detail}")
            else:
                progress.console.print(f"{event.scene}: {event.detail}")

        manifest = build_suite(config, on_event)
    total = len(manifest.scenes)
    print(
        f"{manifest.accepted_count}/{total} scenes accepted in {manifest.seconds or 0.0:.1f} s; "
        f"wrote {config.out / 'manifest.json'}"
    )
    return 0 if manifest.accepted_count == total else 1


def _config(args: argparse.Namespace, suite: SuiteSpec) -> BuildConfig:
    """Check the arguments and return the build's configuration."""
    tools = tuple(t.strip() for t in args.tools.split(",")) if args.tools else suite.tools
    unknown = [t for t in tools if t not in suite.tools]
    if unknown:
        raise ExecutiveError(
            f"--tools: unknown {', '.join(unknown)} (valid: {', '.join(suite.tools)})"
        )
    per_tool = suite.per_tool if args.per_tool is None else args.per_tool
    for option, value in (("--per-tool", per_tool), ("--jobs", args.jobs),
                          ("--max-attempts", args.max_attempts)):  # fmt: skip
        if value < 1:
            raise ExecutiveError(f"{option} must be >= 1, got {value}")
    if args.seed < 0:
        raise ExecutiveError(f"--seed must be >= 0, got {args.seed}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ExecutiveError(f"--out: {out} is a file, expected a folder")
    return BuildConfig(suite, tools, per_tool, args.seed, out, args.jobs, args.max_attempts)
