"""``toolsmith report FILE.json [FILE.json ...]``: write benchmarks as a Markdown report."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from toolsmith.executive.cli.options import Subcommands, add_command, out_option

if TYPE_CHECKING:
    from toolsmith.executive.lab.report import Results

DEFAULT_OUT = "report.md"
"""The report's default path: in the current folder, never over the committed docs."""


def register(commands: Subcommands) -> None:
    """Add ``toolsmith report``.

    Args:
        commands: The top-level subparsers.
    """
    report = add_command(
        commands,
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
        "stem>_<suite>_<plot>.png. A JSON file that is no results file (another benchmark's, "
        "without a list 'cases') is named on stderr and skipped, so a glob over "
        "benchmarks/results/ works. Every results file is checked before anything is written. "
        "Exit code 0 when written, 2 on a missing or malformed results file or when no file "
        "is a results file.",
        epilog="examples: toolsmith report benchmarks/results/real_12_sets_all_configs.json "
        "--out real_benchmark.md; toolsmith report benchmarks/results/*.json --out results.md",
        parents=[
            out_option(
                "FILE.md",
                "report to write, the plots beside it",
                required=False,
                default=DEFAULT_OUT,
            )
        ],
    )
    report.add_argument(
        "results", metavar="FILE.json", nargs="+", help="results files of benchmark runs"
    )
    report.add_argument(
        "--title-prefix",
        default="",
        metavar="TEXT",
        help="words put before every section title of a several-file report (e.g. 'retired' "
        "for results of suites that have since been replaced; the PNG names follow)",
    )
    report.set_defaults(handler=report_command)


def _load_all(paths: list[str]) -> list[Results]:
    """Read every results file, naming on stderr and skipping a JSON file that is none.

    Raises:
        ReportError: A file is missing, unreadable or malformed, or none is a results file (one
            line naming each).
    """
    # The report's modules read case records with the planner's types: imported only now, so
    # that starting the CLI loads no planner code.
    from toolsmith.executive.lab.report import NotResultsError, ReportError, load_results

    loaded: list[Results] = []
    skipped: list[NotResultsError] = []
    for path in paths:
        try:
            loaded.append(load_results(Path(path)))
        except NotResultsError as not_results:
            skipped.append(not_results)
    if not loaded:
        if len(skipped) == 1:
            raise skipped[0]
        reasons = "; ".join(map(str, skipped))
        raise ReportError(f"none of the {len(paths)} files is a results file ({reasons})")
    for skip in skipped:
        print(f"toolsmith: skipping a file that is not a results file: {skip}", file=sys.stderr)
    return loaded


def _uses_trust(config: str) -> bool:
    """Whether a config plans with the feature score (so has sensor trust to drop)."""
    from toolsmith.planner.benchmark import CONFIGS

    # A config this version does not know (a later bench's) is reported with its trust column.
    return CONFIGS[config].use_phi if config in CONFIGS else True


def _unique(names: list[str]) -> list[str]:
    """Return the names with repeats numbered (``paper-sim``, ``paper-sim-2``) so PNGs differ."""
    out: list[str] = []
    for name in names:
        new, i = name, 2
        while new in out:
            new, i = f"{name}-{i}", i + 1
        out.append(new)
    return out


def _title(results: Results) -> str:
    """Return a file's section title: its suite, with ``-no-escalate`` for a trusted-only run."""
    options = results.header.get("options")
    trusted_only = isinstance(options, dict) and options.get("escalate") is False
    from toolsmith.executive.lab.report import suite_of

    return suite_of(results) + ("-no-escalate" if trusted_only else "")


def report_command(args: argparse.Namespace) -> int:
    """Read the files ``args.results``, write the report to ``args.out`` and its PNGs beside it.

    One file gives the one-file report; several give a headline and one section per file (titled
    by its suite), each with its own PNGs ``<out stem>_<suite>_<plot>.png``. Every file is read
    and checked before anything is written.

    Returns:
        0 once the report is written.

    Raises:
        ReportError: A results file is missing or malformed.
        FileAccessError: The report or a plot cannot be written (checked before any is drawn).

    """
    from toolsmith.executive.lab.report import plot_paths, render_markdown, render_report
    from toolsmith.executive.lab.report_plots import write_plots
    from toolsmith.worlds.files import check_output_file, write_atomic

    out = Path(args.out)
    check_output_file(out, "--out")
    loaded = _load_all(list(args.results))
    if len(loaded) == 1:
        plots = [plot_paths(out)]
        text = render_markdown(loaded[0], plots[0], _uses_trust) + "\n"
    else:
        prefix = f"{args.title_prefix.strip()} " if args.title_prefix.strip() else ""
        titles = _unique([prefix + _title(results) for results in loaded])
        plots = [plot_paths(out, title) for title in titles]
        text = render_report(list(zip(titles, loaded, plots, strict=True)), _uses_trust)
    for path in (p for paths in plots for p in paths.values()):
        check_output_file(path, "--out (its plot)")
    for results, paths in zip(loaded, plots, strict=True):
        write_plots(results.cases, paths)
    write_atomic(out, text)
    files = f" from {len(loaded)} files" if len(loaded) > 1 else ""
    cases = sum(len(results.cases) for results in loaded)
    print(f"wrote {out} and {sum(map(len, plots))} plots ({cases} cases{files})")
    return 0
