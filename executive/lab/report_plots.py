"""The report's PNG plots (``toolsmith report``): drawn with matplotlib, Agg backend.

matplotlib is imported only inside :func:`write_plots`, so ``toolsmith report --help`` and the
Markdown rendering of :mod:`executive.lab.report` never load it.
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from toolsmith.executive.lab.report import PLOTS, configs_of, success_by_budget
from toolsmith.executive.lab.sim_metrics import bootstrap_mean, by_scene, physical_failures
from toolsmith.planner.case_record import CaseRecord
from toolsmith.worlds.files import write_atomic


def write_plots(cases: Sequence[CaseRecord], plots: dict[str, Path]) -> None:
    """Write the three PNG plots (matplotlib, Agg backend).

    Args:
        cases: The cases to plot.
        plots: The PNG path of each plot, from :func:`executive.lab.report.plot_paths`.

    Raises:
        FileAccessError: A plot cannot be written (each is written atomically).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    configs = configs_of(cases)
    tools = sorted({c.tool for c in cases})
    simulated = any(c.sim is not None for c in cases)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    width = 0.8 / len(configs)
    for i, name in enumerate(configs):
        xs = [j + (i - (len(configs) - 1) / 2) * width for j in range(len(tools))]
        groups = [[c for c in cases if c.tool == tool and c.config == name] for tool in tools]
        value = physical_failures if simulated else failed_count
        means, errors = _bars(groups, value)
        bars = ax.bar(xs, means, width, yerr=errors, capsize=2, label=name)
        if simulated:  # every failed attempt, rule checks too, as a mark over the bar
            totals, _ = _bars(groups, failed_count)
            ax.scatter(xs, totals, marker="x", color=bars.patches[0].get_facecolor(), zorder=3)
    ax.set_xticks(range(len(tools)), tools)
    what = "physical failures (x: every failed attempt)" if simulated else "failed attempts"
    ax.set(ylabel=f"mean {what}\n(95% CI over scenes)", title=PLOTS["failed_attempts"])
    ax.legend()
    _save(fig, plots["failed_attempts"])
    fig, ax = plt.subplots(figsize=(8, 4.5))
    # Configs with equal curves (the same ranking) would hide each other: vary the dashes.
    for i, name in enumerate(configs):
        curve = success_by_budget(cases, name)
        (line,) = ax.step(
            range(len(curve)),
            [100 * v for v in curve],
            where="post",
            label=name,
            linestyle=("-", "--", ":", "-.")[i % 4],
            linewidth=2.5 - 0.4 * (i % 4),
        )
        band = budget_band(cases, name, len(curve))
        ax.fill_between(range(len(curve)), [100 * lo for lo, _ in band],
                        [100 * hi for _, hi in band], step="post", alpha=0.12,
                        color=line.get_color(), linewidth=0)  # fmt: skip
    ax.set(xlabel="budget k (failed attempts)", ylabel="solved (%, band: 95% CI over scenes)",
           title=PLOTS["success_budget"])  # fmt: skip
    ax.set_ylim(0, 105)
    ax.legend()
    _save(fig, plots["success_budget"])
    fig, ax = plt.subplots(figsize=(8, 4.5))
    # A log axis cannot show 0: a case with no expansions is drawn at 1.
    data = [[max(c.nodes_expanded, 1) for c in cases if c.config == n] for n in configs]
    ax.boxplot(data)
    ax.set_xticks(range(1, len(configs) + 1), configs)
    ax.set_yscale("log")
    ax.set(ylabel="nodes expanded", title=PLOTS["nodes_expanded"])
    _save(fig, plots["nodes_expanded"])


def failed_count(case: CaseRecord) -> float:
    """A case's failed attempts (rule checks and physical failures together)."""
    return float(case.failed_attempts)


def _bars(
    groups: Sequence[Sequence[CaseRecord]], value: Callable[[CaseRecord], float]
) -> tuple[list[float], list[list[float]]]:
    """Each group's mean of ``value`` and its error bars (below, above); no bar for no cases.

    A group without cases gets NaN (no bar, not a bar at 0, which would read "no failure").
    """
    means, low, high = [], [], []
    for group in groups:
        if not group:
            means.append(math.nan)
            low.append(0.0)
            high.append(0.0)
            continue
        ci = bootstrap_mean(by_scene(group, value))
        means.append(ci.mean)
        low.append(ci.mean - ci.low)
        high.append(ci.high - ci.mean)
    return means, [low, high]


def budget_band(cases: Sequence[CaseRecord], config: str, points: int) -> list[tuple[float, float]]:
    """Return the 95 % bootstrap interval (over scenes) of the solved fraction within k, k < points.

    Args:
        cases: The cases (of any configs).
        config: The config whose curve it bands.
        points: How many budgets (0 .. points - 1), as long as its curve.
    """
    group = [c for c in cases if c.config == config]
    band = []
    for k in range(points):

        def within(case: CaseRecord, k: int = k) -> float:
            return float(case.success and case.failed_attempts <= k)

        ci = bootstrap_mean(by_scene(group, within))
        band.append((ci.low, ci.high))
    return band


def _save(fig: Any, path: Path) -> None:
    """Render a figure to PNG bytes, write them atomically and free the figure.

    Raises:
        FileAccessError: The file cannot be written (a full disk keeps the previous one).
    """
    import matplotlib.pyplot as plt

    fig.tight_layout()
    png = io.BytesIO()
    try:
        fig.savefig(png, format="png", dpi=100)
    finally:
        plt.close(fig)
    write_atomic(path, png.getvalue())
