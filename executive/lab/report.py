"""Benchmark results JSON -> the paper's tables as Markdown and PNG plots (``toolsmith report``).

Reads the ``cases`` of a results file written by ``toolsmith bench real`` (or ``bench sim``, whose
cases may add ``wall_s``, ``sim_s``, ``tool_built`` and ``first_tool``). Several files make one
report (:func:`render_report`): a headline, then one section per file. The functions here are pure
except :func:`load_results` (reads the file); the PNGs are drawn by
:func:`executive.lab.report_plots.write_plots`, which alone imports matplotlib.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.scene_verification import works_needed
from toolsmith.executive.lab.sim_metrics import (
    BUDGET,
    PAIRED_VALUES,
    bootstrap_mean,
    by_scene,
    config_metrics,
    interval,
    paired_cases,
    paired_difference,
    physical_failures,
)
from toolsmith.planner.case_record import (
    TABLE3_TITLE,
    CaseRecord,
    CaseRecordError,
    configs_of,
    read_cases,
    table3,
)
from toolsmith.worlds.errors import FileAccessError
from toolsmith.worlds.files import decode_text

TABLE2_CONFIGS = ("wastar+ff", "ehc+ff")
"""The paper's Table 2 configs (weighted A* and enforced hill climbing with FF)."""

ADAPT_SUITE = "adapt-sim"
"""The suite whose headline adds the right tool built and the right first tool."""

PAPER_NOTES = {
    "paper-sim": {
        "budget": "Paper (real objects): FS+H: about 2.3 failed attempts on average with trusted "
        "sensors; 86.67% success within a budget of 8 failed attempts; 100% only within 39",
    },
    ADAPT_SUITE: {"adaptability": "Paper (real objects): adaptability: 27/30 right tool"},
}
"""Suite -> report section -> the paper's figures quoted there (multi-file reports only)."""


class ReportError(ExecutiveError):
    """A results file cannot be reported: missing, not JSON, no cases or a malformed case."""


class NotResultsError(ReportError):
    """A JSON file that is no results file at all (no list ``cases``): another benchmark's."""


@dataclass(frozen=True)
class Results:
    """A results file: its header fields (created, command, ...) and its cases."""

    source: str
    header: dict[str, Any]
    cases: tuple[CaseRecord, ...]


def parse_case(raw: object, where: str) -> CaseRecord:
    """Validate one entry of ``cases`` (see :meth:`planner.case_record.CaseRecord.from_json`).

    Raises:
        ReportError: Not an object, a field missing, or a field of the wrong type (the message
            starts with ``where``, e.g. ``results.json: cases[3]``).

    """
    try:
        return CaseRecord.from_json(raw, where)
    except CaseRecordError as exc:
        raise ReportError(str(exc)) from None


def load_results(path: Path) -> Results:
    """Read and validate a results JSON file.

    Raises:
        NotResultsError: The file is JSON but no results file (no list ``cases``).
        ReportError: The file is missing or unreadable, not JSON, has no cases, or a case is
            malformed (the message names the file, the case index and the field).

    """
    try:
        text = decode_text(path.read_bytes(), str(path))
    except OSError as exc:
        raise ReportError(f"{path}: cannot read results file ({exc.strerror or exc})") from None
    except FileAccessError as exc:
        raise ReportError(str(exc)) from None
    try:
        data = json.loads(text)
    except RecursionError:
        raise ReportError(f"{path}: nested too deeply to read as JSON") from None
    except json.JSONDecodeError as exc:
        raise ReportError(f"{path}:{exc.lineno}:{exc.colno}: not valid JSON: {exc.msg}") from None
    if not isinstance(data, dict) or not isinstance(data.get("cases"), list):
        raise NotResultsError(f"{path}: expected an object with a list 'cases'")
    if not data["cases"]:
        raise ReportError(f"{path}: no cases to report")
    try:
        cases = read_cases(data["cases"], str(path))
    except CaseRecordError as exc:
        raise ReportError(str(exc)) from None
    header = {k: v for k, v in data.items() if k not in ("cases", "summary")}
    return Results(str(path), header, cases)


def suite_of(results: Results) -> str:
    """Return the results' suite: header ``options.suite``, else the file stem."""
    options = results.header.get("options")
    suite = options.get("suite") if isinstance(options, dict) else None
    return suite if isinstance(suite, str) and suite else Path(results.source).stem


def _mean(values: Sequence[float]) -> float:
    """Return the arithmetic mean of a non-empty sequence."""
    return sum(values) / len(values)


def mean_of(cases: Sequence[CaseRecord], config: str, attr: str) -> float | None:
    """Return the mean of ``attr`` over one config's cases, None when it has none."""
    values = [getattr(c, attr) for c in cases if c.config == config]
    values = [v for v in values if v is not None]
    return _mean(values) if values else None


def success_by_budget(cases: Sequence[CaseRecord], config: str) -> list[float]:
    """Return the fraction of a config's cases solved within k failed attempts, k = 0..max.

    ``max`` is the largest failed-attempt count of any case (of any config), so every config's
    curve has the same length.
    """
    top = max(c.failed_attempts for c in cases)
    rows = [c for c in cases if c.config == config]
    return [
        sum(c.success and c.failed_attempts <= k for c in rows) / len(rows) for k in range(top + 1)
    ]


def _row(cells: Sequence[str]) -> str:
    """Return a Markdown table row."""
    return "| " + " | ".join(cells) + " |"


def _table(head: Sequence[str], rows: Sequence[Sequence[str]], right_from: int = 1) -> str:
    """Return a Markdown table, columns from ``right_from`` on right-aligned."""
    align = ["---" if i < right_from else "---:" for i in range(len(head))]
    return "\n".join([_row(head), _row(align), *(_row(r) for r in rows)])


def _groups(cases: Sequence[CaseRecord]) -> list[tuple[str, list[CaseRecord]]]:
    """Return the rows of the means tables: each domain/tool, each domain, then all."""
    domains = sorted({c.domain or "-" for c in cases})
    out: list[tuple[str, list[CaseRecord]]] = []
    for domain in domains:
        in_domain = [c for c in cases if (c.domain or "-") == domain]
        for tool in sorted({c.tool for c in in_domain}):
            out.append((f"{domain} / {tool}", [c for c in in_domain if c.tool == tool]))
        if len(domains) > 1:
            out.append((f"**{domain}**", in_domain))
    out.append(("**all**", list(cases)))
    return out


def means_table(cases: Sequence[CaseRecord], configs: Sequence[str]) -> str:
    """Return the Table 1 shape: mean failed attempts and nodes expanded per config and tool."""
    head = ["domain / tool"]
    for name in configs:
        head += [f"{name} failed", f"{name} nodes"]
    rows = []
    for label, group in _groups(cases):
        cells = [label]
        for name in configs:
            failed = mean_of(group, name, "failed_attempts")
            nodes = mean_of(group, name, "nodes_expanded")
            cells += ["-", "-"] if failed is None else [f"{failed:.2f}", f"{nodes:.0f}"]
        rows.append(cells)
    return _table(head, rows)


def trust_table(
    cases: Sequence[CaseRecord], configs: Sequence[str], uses_trust: Callable[[str], bool]
) -> str:
    """Return Table 3 (:func:`planner.case_record.table3`) as Markdown.

    Configs for which ``uses_trust`` is false (no feature score, so no trust to drop) show
    ``-`` as trusted.
    """
    head, rows = table3(cases, configs, uses_trust)
    return _table(head, rows)


def budget_points(top: int) -> list[int]:
    """Return the budgets the Markdown table lists: 0..10, then every 10, then ``top``."""
    points = [k for k in range(min(top, 10) + 1)]
    points += list(range(20, top, 10))
    if top not in points:
        points.append(top)
    return points


def budget_table(cases: Sequence[CaseRecord], configs: Sequence[str]) -> str:
    """Return the success rate within a budget of k failed attempts, one column per config."""
    curves = {name: success_by_budget(cases, name) for name in configs}
    top = len(next(iter(curves.values()))) - 1
    rows = [[str(k)] + [f"{100 * curves[n][k]:.1f}%" for n in configs] for k in budget_points(top)]
    return _table(["budget k", *configs], rows)


def overall_table(cases: Sequence[CaseRecord], configs: Sequence[str]) -> str:
    """Return per config: successes, means, and the seconds fields that are present."""
    extra = [
        (attr, label)
        for attr, label in (
            ("search_seconds", "search s"),
            ("wall_s", "wall s"),
            ("sim_s", "sim s"),
        )
        if any(getattr(c, attr) is not None for c in cases)
    ]
    head = ["config", "success", "failed attempts", "nodes", *(label for _, label in extra)]
    rows = []
    for name in configs:
        group = [c for c in cases if c.config == name]
        cells = [name, f"{sum(c.success for c in group)}/{len(group)}"]
        cells += [
            f"{mean_of(group, name, 'failed_attempts'):.2f}",
            f"{mean_of(group, name, 'nodes_expanded'):.0f}",
        ]
        for attr, _ in extra:
            value = mean_of(group, name, attr)
            cells.append("-" if value is None else f"{value:.3f}")
        rows.append(cells)
    return _table(head, rows)


def framed(configs: Sequence[str]) -> list[str]:
    """Return the configs with ``oracle`` first and ``random`` last: each result between them."""
    middle = [c for c in configs if c not in ("oracle", "random")]
    return (
        [c for c in ("oracle",) if c in configs] + middle + [c for c in ("random",) if c in configs]
    )


def metrics_table(
    cases: Sequence[CaseRecord], configs: Sequence[str], cap: int | None = None
) -> str | None:
    """Return the metrics per config, between the oracle and random.

    Means are over cases with 95 % bootstrap intervals over scenes. For simulated cases the
    physical failures leave out the rule checks (a part that does not fit the jaws counts:
    that check reads its true size), ``vs random`` is their mean over random's on the same
    cases, and the paired column is the per-case difference from random in physical failures;
    for ``bench real``
    cases (an oracle judges every construction, so there is no physics) the paired column is the
    difference in failed attempts. A scene counts as solved within the budget when it is in 2
    of its 3 copies (the rule a pair works by). ``censored``: unsolved cases the run's
    ``--budget`` (``cap``) stopped. ``execution failures``: the physical failures of the arm,
    not the pair, that the executive's recoveries did not mend (mean a case); ``recoveries``:
    plans started again after one, summed; ``truth lost to execution``: cases whose recorded
    truth pair the arm gave up on. None with a single config and no random.
    """
    ordered = framed(configs)
    if len(ordered) < 2 and "random" not in ordered:
        return None
    simulated = any(c.sim is not None for c in cases)
    metrics = {name: config_metrics(cases, name, cap=cap) for name in ordered}
    if not simulated:
        return _real_metrics(cases, ordered, metrics)
    random_physical = (
        interval(metrics["random"], "physical_failures") if "random" in metrics else None
    )
    head = [
        "config", "solved", f"solved within {BUDGET}", f"scenes solved within {BUDGET}",
        "censored", "failed attempts [95% CI]", "physical failures [95% CI]", "rule checks",
        "vs random", "physical minus random, paired [95% CI]",
        "causes (jaw fit/reach/grasp/use)", "execution failures", "recoveries",
        "truth lost to execution",
    ]  # fmt: skip
    rows = []
    for name in ordered:
        m = metrics[name]
        physical = interval(m, "physical_failures")
        ratio = "-"
        baseline = _random_mean_on(cases, name) if random_physical is not None else None
        if baseline is not None and baseline > 0:
            ratio = f"{physical.mean / baseline:.2f}"
        c = m["causes"]
        paired = paired_difference(cases, name, "random") if name != "random" else None
        n = m["cases"]
        rows.append([name, f"{m['solved']}/{n}", f"{m['solved_within_budget']}/{n}",
                     f"{m['scenes_solved_within_budget']}/{m['scenes']}", str(m["censored"]),
                     interval(m, "failed_attempts").describe(), physical.describe(),
                     f"{interval(m, 'rule_checks').mean:.2f}", ratio,
                     paired.describe() if paired is not None else "-",
                     f"{c['jaw_fit']}/{c['reach']}/{c['grasp']}/{c['use_short']}",
                     f"{interval(m, 'execution_failures').mean:.2f}",
                     str(m["recoveries"]), str(m["truth_lost_to_execution"])])  # fmt: skip
    return _table(head, rows)


PAIRED_COLUMNS = (
    ("failed_attempts", "failed attempts"),
    ("physical_failures", "physical failures"),
    ("physical_failures_both_solved", "physical failures, cases both solved"),
    ("solved_within_budget", f"solved within {BUDGET}"),
    ("solved_first_try", "solved at the first try"),
)
"""The paired table's columns: :data:`~executive.lab.sim_metrics.PAIRED_VALUES` key, heading."""


def paired_table(cases: Sequence[CaseRecord], configs: Sequence[str]) -> str | None:
    """Return each config's paired differences from random, or None without random.

    Every cell is the mean per-case difference (config minus random, the same copy of the
    same scene) with its 95 % interval over scenes, and the number of pairs it is over; an
    interval that holds 0 does not tell the two apart.
    """
    if "random" not in configs:
        return None
    rows = []
    for name in framed(configs):
        if name == "random":
            continue
        row = [name]
        for key, _ in PAIRED_COLUMNS:
            value, only = PAIRED_VALUES[key]
            delta = paired_difference(cases, name, "random", value, only)
            pairs = len(paired_cases(cases, name, "random", only))
            row.append("-" if delta is None else f"{delta.describe()} ({pairs})")
        rows.append(row)
    if not rows:
        return None
    return _table(["config", *(head for _, head in PAIRED_COLUMNS)], rows)


def _copies_rule(cases: Sequence[CaseRecord]) -> str:
    """Say how many of a scene's copies must be solved, from the copies the cases ran."""
    one = [c for c in cases if c.config == cases[0].config] if cases else []
    copies = max((len(v) for v in by_scene(one, lambda c: 0.0).values()), default=1)
    needed = works_needed(copies)
    return f"{needed} of its {copies} copies" if copies > 1 else "its one copy"


def _random_mean_on(cases: Sequence[CaseRecord], config: str) -> float | None:
    """Random's mean physical failures over the cases ``config`` ran too (None: no such case)."""
    names = {c.case for c in cases if c.config == config}
    values = [physical_failures(c) for c in cases if c.config == "random" and c.case in names]
    return sum(values) / len(values) if values else None


def _real_metrics(
    cases: Sequence[CaseRecord], ordered: Sequence[str], metrics: Mapping[str, Any]
) -> str:
    """Return the metrics table of ``bench real`` cases (no physics: failed attempts only)."""
    head = ["config", "solved", f"solved within {BUDGET}", "failed attempts [95% CI]",
            "failed minus random, paired [95% CI]"]  # fmt: skip
    rows = []
    for name in ordered:
        m = metrics[name]
        paired = None
        if name != "random":
            paired = paired_difference(cases, name, "random", lambda c: float(c.failed_attempts))
        n = m["cases"]
        rows.append([name, f"{m['solved']}/{n}", f"{m['solved_within_budget']}/{n}",
                     interval(m, "failed_attempts").describe(),
                     paired.describe() if paired is not None else "-"])  # fmt: skip
    return _table(head, rows)


def adapt_counts(cases: Sequence[CaseRecord]) -> tuple[int, int | None, int] | None:
    """Return (right tool built, right first tool, cases); a case that built nothing is wrong.

    The right first tool is None when no such case has ``first_tool`` (older files); the whole
    result is None when no case has ``tool_built``.
    """
    if not any(c.tool_built is not None for c in cases):
        return None
    right = sum(c.tool_built in _right(c) for c in cases)
    first = None
    if any(c.first_tool is not None for c in cases):
        first = sum(c.first_tool in _right(c) for c in cases)
    return right, first, len(cases)


def _right(case: CaseRecord) -> tuple[str, ...]:
    """Return the right tools of a case: those working in its scene, else its designated one."""
    return case.right_tools if case.right_tools is not None else (case.tool,)


def adaptability_table(cases: Sequence[CaseRecord], configs: Sequence[str]) -> str | None:
    """Return per config how often the tool built (and the first tool) was the right one.

    Returns None without ``tool_built``, or when no case's task allows another tool than its
    own (an adaptability case records ``right_tools``; in a retired suite its ``task`` differs
    from ``tool``); the "right first tool" column needs ``first_tool``.
    """
    if not any(c.task is not None and (c.task != c.tool or c.right_tools) for c in cases):
        return None
    counts = {name: adapt_counts([c for c in cases if c.config == name]) for name in configs}
    if not any(counts.values()):
        return None
    has_first = any(c.first_tool is not None for c in cases if c.tool_built is not None)
    rows = []
    for name, count in counts.items():
        if count is not None:
            right, first, n = count
            firsts = [f"{first}/{n}" if first is not None else "-"] if has_first else []
            rows.append([name, f"{right}/{n}", *firsts, f"{100 * right / n:.1f}%"])
    head = ["config", "right tool", *(["right first tool"] if has_first else []), "accuracy"]
    return _table(head, rows)


PLOTS = {
    "failed_attempts": "Mean failed attempts per config and tool",
    "success_budget": "Success rate against the budget of failed attempts",
    "nodes_expanded": "Nodes expanded per case (log scale)",
}
"""Plot name (file suffix) -> its caption in the report."""


def plot_paths(out: Path, suite: str | None = None) -> dict[str, Path]:
    """Return the PNG beside the report ``out`` for each plot.

    The name is ``<stem>_<plot>.png``, or ``<stem>_<suite>_<plot>.png`` when ``suite`` is given
    (characters other than letters, digits, ``.``, ``_`` and ``-`` become ``-``).
    """
    stem = out.stem if suite is None else f"{out.stem}_{re.sub(r'[^A-Za-z0-9._-]+', '-', suite)}"
    return {name: out.with_name(f"{stem}_{name}.png") for name in PLOTS}


def run_cap(header: Mapping[str, Any]) -> int | None:
    """Return the run's ``--budget`` from a results header, or None (no cap, or not a number).

    ``bench sim`` and ``bench real`` keep it in ``options``; a header without them may hold it
    at its top.
    """
    options = header.get("options")
    budget = options.get("budget") if isinstance(options, dict) else header.get("budget")
    if not isinstance(budget, int) or isinstance(budget, bool):
        return None
    return budget


def censoring_note(cap: int | None) -> str:
    """Return the sentence that says a run's counts are capped by its ``--budget``, or "".

    A case stopped after ``cap`` failed attempts counts only the attempts it made, so every
    count is capped at ``cap``: the means are restricted means (each a lower bound of the
    uncapped mean), and the ratio and the paired difference compare restricted means.

    Args:
        cap: The run's ``--budget`` (None: no cap, no note).
    """
    if cap is None:
        return ""
    return (
        f" Cases stopped after {cap} failed attempts (`--budget {cap}`; the censored column "
        f"counts them): every count is capped at {cap}, so the means are restricted means, "
        "lower bounds of the uncapped ones, and the ratio and the paired difference compare "
        "those restricted means."
    )


def render_body(
    results: Results,
    plots: dict[str, Path],
    uses_trust: Callable[[str], bool],
    level: int = 2,
    notes: Mapping[str, str] | None = None,
) -> list[str]:
    """Return one file's report lines below its title: source, tables, budget and plot links.

    Args:
        results: The results file.
        plots: Its PNGs, from :func:`plot_paths`.
        uses_trust: Whether a config has sensor trust to drop (else Table 3 shows ``-``).
        level: The Markdown heading level of the sections.
        notes: A line to add at the end of a section, by key: ``table1``, ``table2``, ``table3``,
            ``adaptability``, ``budget``.

    """
    cases, configs = results.cases, configs_of(results.cases)
    table1 = [c for c in configs if c not in TABLE2_CONFIGS]
    table2 = [c for c in configs if c in TABLE2_CONFIGS]
    if table2 and "fs+h" in configs:
        table2.insert(0, "fs+h")
    parts = [f"Source: `{results.source}`, {len(cases)} cases."]
    for key in ("created", "command", "complete"):
        if key in results.header:
            parts.append(f"- {key}: `{results.header[key]}`")

    def section(key: str, title: str, *body: str) -> None:
        parts.extend(["", f"{'#' * level} {title}", "", *body])
        if notes and key in notes:
            parts.extend(["", notes[key]])

    section("overall", "Overall", overall_table(cases, configs))
    cap = run_cap(results.header)
    metrics = metrics_table(cases, configs, cap)
    if metrics is not None:
        key = (
            "Means over cases, 95 % bootstrap intervals over scenes (every copy of a scene "
            "resampled with it); rule checks are the instant checks of what the robot is given "
            "(no magnet, no tip, no jaws), no physics spent; a part that does not fit the jaws "
            "is a physical failure (the check reads its true size); a scene is solved within "
            f"{BUDGET} when it is in {_copies_rule(cases)}; paired: the same cases under both "
            "configs."
        )
        key += censoring_note(cap)
        section("metrics", "Metrics beside the oracle and random", key, "", metrics)
    simulated = any(c.sim is not None for c in cases)
    paired = paired_table(cases, configs) if metrics is not None and simulated else None
    if paired is not None:
        key = (
            "Each config minus random on the same cases: mean per-case difference [95 % "
            "bootstrap interval over scenes] (pairs). An interval that holds 0 does not tell "
            "the config from random. Under a `--budget` cap the counts are capped (see above); "
            "the column of the cases both solved has no capped count, but its cases are chosen "
            "by their outcome."
        )
        section("paired", "Paired with random", key, "", paired)
    if table1:
        table = means_table([c for c in cases if c.config in table1], table1)
        section("table1", "Table 1: mean failed attempts and nodes expanded", table)
    if table2:
        table = means_table([c for c in cases if c.config in table2], table2)
        section("table2", "Table 2: weighted A* and enforced hill climbing with FF", table)
    section("table3", TABLE3_TITLE, trust_table(cases, configs, uses_trust))
    adapt = adaptability_table(cases, configs)
    if adapt is not None:
        section("adaptability", "Adaptability: the right tool built", adapt)
    fraction = "Fraction of cases solved within k failed attempts."
    table = budget_table(cases, configs)
    section("budget", "Success against the budget of failed attempts", fraction, "", table)
    section("plots", "Plots")
    for name, path in plots.items():
        parts += [f"![{PLOTS[name]}]({path.name})", ""]
    return parts


def render_markdown(
    results: Results, plots: dict[str, Path], uses_trust: Callable[[str], bool]
) -> str:
    """Return the whole report of one file: source, tables, success against budget and plots."""
    return "\n".join(["# Benchmark results", "", *render_body(results, plots, uses_trust)])


HEADLINE_KEY = (
    "Per config (oracle first, random last): successes/cases, mean failed attempts "
    "[95 % bootstrap interval over scenes]."
)
"""The line above the headlines that says what their numbers are."""


def headline(title: str, results: Results) -> str:
    """Return one file's headline line, led by ``title``: per config successes/cases, mean failed.

    Configs run oracle first and random last (:func:`framed`), so each stands between its floor
    and its baseline; the mean of failed attempts has its 95 % bootstrap interval over scenes.
    For the adapt-sim suite each config adds the right tool built and the right first tool.
    """
    cells = []
    for name in framed(configs_of(results.cases)):
        group = [c for c in results.cases if c.config == name]
        failed = bootstrap_mean(by_scene(group, lambda c: c.failed_attempts)).describe()
        cell = f"{name} {sum(c.success for c in group)}/{len(group)}, {failed} failed"
        counts = adapt_counts(group) if suite_of(results) == ADAPT_SUITE else None
        if counts is not None:
            right, first, n = counts
            cell += f", right tool built {right}/{n}"
            cell += "" if first is None else f", right first tool {first}/{n}"
        cells.append(cell)
    return f"- **{title}** ({len(results.cases)} cases): " + "; ".join(cells)


def render_report(
    sections: Sequence[tuple[str, Results, dict[str, Path]]], uses_trust: Callable[[str], bool]
) -> str:
    """Return the report of several files: a headline, then a section per file.

    Args:
        sections: Per file its section title, results and PNGs (from :func:`plot_paths`).
        uses_trust: As for :func:`render_body`.

    """
    parts = ["# Benchmark results", "", "## Headline", "", HEADLINE_KEY, ""]
    parts += [headline(title, results) for title, results, _ in sections]
    for title, results, plots in sections:
        notes = PAPER_NOTES.get(suite_of(results))
        body = render_body(results, plots, uses_trust, level=3, notes=notes)
        parts += ["", f"## {title}", "", *body[:-1]]
    return "\n".join(parts) + "\n"
