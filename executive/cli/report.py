"""``toolsmith report FILE.json [FILE.json ...]``: write benchmarks as a Markdown report."""

from __future__ import annotations

import argparse
from pathlib import Path

from toolsmith.executive.lab.report import (
    ReportError,
    Results,
    load_results,
    plot_paths,
    render_markdown,
    render_report,
    suite_of,
)
from toolsmith.executive.lab.report_plots import write_plots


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
    return suite_of(results) + ("-no-escalate" if trusted_only else "")


def report_command(args: argparse.Namespace) -> int:
    """Read the files ``args.results``, write the report to ``args.out`` and its PNGs beside it.

    One file gives the one-file report; several give a headline and one section per file (titled
    by its suite), each with its own PNGs ``<out stem>_<suite>_<plot>.png``. Every file is read
    and checked before anything is written.

    Returns:
        0 once the report is written.

    Raises:
        ReportError: A results file is missing or malformed, or the report cannot be written.

    """
    loaded = [load_results(Path(path)) for path in args.results]
    out = Path(args.out)
    if len(loaded) == 1:
        plots = [plot_paths(out)]
        text = render_markdown(loaded[0], plots[0], _uses_trust) + "\n"
    else:
        titles = _unique([_title(results) for results in loaded])
        plots = [plot_paths(out, title) for title in titles]
        text = render_report(list(zip(titles, loaded, plots, strict=True)), _uses_trust)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        for results, paths in zip(loaded, plots, strict=True):
            write_plots(results.cases, paths)
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ReportError(f"{out}: cannot write the report ({exc.strerror or exc})") from None
    files = f" from {len(loaded)} files" if len(loaded) > 1 else ""
    cases = sum(len(results.cases) for results in loaded)
    print(f"wrote {out} and {sum(map(len, plots))} plots ({cases} cases{files})")
    return 0
