"""``toolsmith replay TRACE [--tick N] [--dot]``: a run's story and its tree at a tick.

The story names the scenario, what perception found, each plan with its statistics, each
construction attempt with its score, outcome and measurements, the replans and the escalation to
untrusted sensors, and the final summary; a run that crashed, was aborted or whose trace was cut
short is marked so. The ``perception`` and ``scores`` events are free-form, so they are told in
brief (counts, names, the best few). Reads the trace alone: no py_trees, no simulator.
"""

from __future__ import annotations

import argparse
import math
import shutil
import textwrap
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from toolsmith.executive.cli.options import Subcommands, add_command

if TYPE_CHECKING:
    from toolsmith.executive.trace import TraceContents
    from toolsmith.executive.trace_tree import TreeSnapshot

TABLE_ROWS = 12
"""A free-form table shows at most this many rows, then how many more there are."""

CELL_CHARS = 28
"""A free-form table's cell is cut to this many characters (with an ellipsis)."""


def outcome_words(outcome: str) -> str:
    """Return an attempt's outcome as words."""
    from toolsmith.planner.construction import Outcome

    words = {
        Outcome.SUCCESS: "SUCCESS",
        Outcome.ATTACH_FAILED: "ATTACH FAILED (the parts would not hold together)",
        Outcome.USE_FAILED: "USE FAILED (the tool did not do the task)",
        Outcome.VETOED: "VETOED by the operator",
    }
    return words.get(outcome, outcome)  # type: ignore[call-overload]


def register(commands: Subcommands) -> None:
    """Add ``toolsmith replay``.

    Args:
        commands: The top-level subparsers.
    """
    replay = add_command(
        commands,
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
        "--tick",
        type=int,
        default=None,
        metavar="N",
        help="draw the tree as it was at tick N (default: the story, then the last tick)",
    )
    replay.add_argument(
        "--dot", action="store_true", help="print the tree as Graphviz dot text, no story"
    )
    replay.set_defaults(handler=replay_command)


def replay_command(args: argparse.Namespace) -> int:
    """Print the story of a trace, or the tree at ``--tick`` (as dot with ``--dot``).

    Returns:
        0 when the trace was read.

    Raises:
        TraceError: when the trace cannot be read, is corrupt before its last line, records no
            tree for ``--tick``/``--dot``, or ``--tick`` lies outside its ticks.
    """
    from toolsmith.executive.trace import load_trace
    from toolsmith.executive.trace_tree import render_dot, tick_range, tree_at_tick

    contents = load_trace(Path(args.trace))
    span = tick_range(contents)
    tick = args.tick if args.tick is not None else (span[1] if span else None)
    if args.dot or args.tick is not None:
        snapshot = tree_at_tick(contents, tick if tick is not None else 0)
        print(render_dot(snapshot) if args.dot else tree_section(snapshot), end="")
        return 0
    width = shutil.get_terminal_size((80, 24)).columns
    print("\n".join(tell_story(contents, width)))
    if tick is not None and any(e["event"] == "tree" for e in contents.events):
        print()
        print(tree_section(tree_at_tick(contents, tick)), end="")
    return 0


def tree_section(snapshot: TreeSnapshot) -> str:
    """Return the heading and the ASCII drawing of a tree snapshot."""
    from toolsmith.executive.trace_tree import render_ascii

    heading = f"tree at tick {snapshot.tick}, structure from tick {snapshot.tree_tick}:"
    return f"{heading}\n{render_ascii(snapshot)}"


def tell_story(contents: TraceContents, width: int | None = None) -> list[str]:
    """Return the run's story, a line a step, from its events in order.

    Args:
        contents: The trace.
        width: The terminal's width: tables are split and long lines wrapped to fit it
            (default: no limit).
    """
    story = _Story(width)
    for event in contents.events:
        story.tell(event)
    lines = [*_header(contents), *story.lines, *story.ending(contents)]
    return lines if width is None else fit_lines(lines, width)


def _header(contents: TraceContents) -> list[str]:
    """Return the trace's file, size and ticks, and the scenario line."""
    from toolsmith.executive.trace_tree import tick_range

    span = tick_range(contents)
    ticks = f", ticks {span[0]} to {span[1]}" if span else ", no ticks"
    lines = [f"trace {contents.path}: {len(contents.events)} events{ticks}"]
    start = next((e for e in contents.events if e["event"] == "start"), None)
    if start is None:
        lines.append("scenario: not recorded (the trace has no start event)")
    else:
        extras = ", ".join(
            f"{key} {_value(start[key])}"
            for key in ("seed", "budget", "operator")
            if start.get(key) is not None
        )
        lines.append(f"scenario: {start.get('scenario', '?')}" + (f" ({extras})" if extras else ""))
    return lines


def _value(value: object) -> str:
    """Return a value for the story: floats with four significant digits."""
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _phi(value: object) -> str:
    """Return a feature score: three decimals, or 'no feature score'."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return f"phi {value:.3f}"
    return "no feature score" if value is None else f"phi {value}"


def _trust(value: object) -> str:
    """Return the trust flag in words."""
    from toolsmith.planner.construction import trust_words

    return trust_words(value is not False)


def _at(event: Mapping[str, object]) -> str:
    """Return an event's wall time as ``t 1.23 s``."""
    t_wall = event.get("t_wall")
    return f"t {t_wall:.2f} s" if isinstance(t_wall, int | float) else "t ?"


def _brief(value: object, limit: int = 6) -> str:
    """Return a free-form value in brief: names of listed objects, counts, scalars."""
    if isinstance(value, list):
        names = [str(v.get("name", v)) if isinstance(v, dict) else _value(v) for v in value]
        shown = ", ".join(names[:limit]) + (
            f", … (+{len(names) - limit})" if len(names) > limit else ""
        )
        return f"{len(value)}: {shown}" if value else "none"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} {_brief(v, 3)}" for k, v in list(value.items())[:limit]) + "}"
    return _value(value)


def _records(value: object) -> dict[str, Mapping[str, object]] | None:
    """Return a free-form field as named records, when it is a table: else None.

    A mapping of mappings (objects by name) or a list of mappings with more than a name (the
    top candidates) is a table; anything else is told in brief.
    """
    if isinstance(value, Mapping) and value and all(isinstance(v, Mapping) for v in value.values()):
        return {str(k): v for k, v in value.items()}
    if isinstance(value, list) and value and all(isinstance(v, Mapping) for v in value):
        if all(set(v) <= {"name"} for v in value):
            return None
        return {str(v.get("name", i + 1)): v for i, v in enumerate(value)}
    return None


def _number(value: object) -> float | None:
    """Return a recorded score as a number (``"-inf"`` included), else None."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int | float):
        return float(value)
    if value in ("-inf", "inf", "nan"):
        return float(str(value))
    return None


def _score_key(value: object) -> float:
    """Return a score for ranking: a number, or -inf for what is none."""
    number = _number(value)
    return -math.inf if number is None else number


def _cell(value: object) -> str:
    """Return one table cell: numbers to 3 digits, a vector as a list, a score map by its best."""
    if isinstance(value, bool):
        text = "yes" if value else "no"
    elif isinstance(value, float):
        text = f"{value:.3g}"
    elif isinstance(value, list) and all(_number(v) is not None for v in value):
        text = ", ".join(f"{_number(v):.3g}" for v in value)
    elif (
        isinstance(value, Mapping) and value and all(_number(v) is not None for v in value.values())
    ):
        best = max(value, key=lambda k: _score_key(value[k]))
        text = f"{best} {_value(value[best])}" if len(value) > 1 else _value(value[best])
    else:
        text = _brief(value, 3)
    return text if len(text) <= CELL_CHARS else text[: CELL_CHARS - 1] + "…"


def short_table(
    title: str, rows: Mapping[str, Mapping[str, object]], width: int | None = None
) -> list[str]:
    """Return named records as aligned text tables, at most :data:`TABLE_ROWS` rows.

    A score map (action -> score) shows its best entry, so a row stays one short line. With a
    ``width``, columns that do not fit go to a further table that repeats the name column, so
    no cell is cut.
    """
    columns = list(dict.fromkeys(k for r in rows.values() for k in r if k != "name"))
    body = [[name, *(_cell(r.get(c, "")) for c in columns)] for name, r in rows.items()]
    shown = body[:TABLE_ROWS]
    grid = [[title, *columns], *shown]
    widths = [max(len(row[i]) for row in grid) for i in range(len(grid[0]))]
    lines: list[str] = []
    for group in _column_groups(widths, width):
        lines.extend(
            "  " + "  ".join(row[i].ljust(widths[i]) for i in group).rstrip() for row in grid
        )
    if len(body) > TABLE_ROWS:
        lines.append(f"  … (+{len(body) - TABLE_ROWS} more)")
    return lines


def _column_groups(widths: list[int], width: int | None) -> list[list[int]]:
    """Return the columns of each table: the name column plus what fits in ``width``."""
    if width is None:
        return [list(range(len(widths)))]
    groups: list[list[int]] = []
    group = [0]
    used = 2 + widths[0]
    for i in range(1, len(widths)):
        if len(group) > 1 and used + 2 + widths[i] > width:
            groups.append(group)
            group, used = [0], 2 + widths[0]
        group.append(i)
        used += 2 + widths[i]
    groups.append(group)
    return groups


def fit_lines(lines: list[str], width: int) -> list[str]:
    """Return the story's lines wrapped at ``width``, continued lines indented by four spaces."""
    out: list[str] = []
    for line in lines:
        if len(line) <= width:
            out.append(line)
            continue
        indent = " " * (len(line) - len(line.lstrip()))
        out.extend(
            textwrap.wrap(line, width, subsequent_indent=indent + "    ", break_long_words=False)
        )
    return out


class _Story:
    """Accumulates the story's lines, remembering what a later event needs (trust, failures)."""

    def __init__(self, width: int | None = None) -> None:
        self.width = width
        self.lines: list[str] = []
        self.trust: bool | None = None
        self.failures: list[str] = []
        self.trees = 0
        self.trajectories: dict[str, list[float]] = {}
        self.summary: Mapping[str, object] | None = None
        self.others: dict[str, int] = {}

    def tell(self, event: Mapping[str, object]) -> None:
        """Add the lines of one event."""
        name = str(event["event"])
        teller: Callable[[Mapping[str, object]], None] | None = {
            "perception": self._free_form,
            "scores": self._free_form,
            "plan": self._plan,
            "attempt": self._attempt,
            "tree": self._tree,
            "trajectory": self._trajectory,
            "summary": self._summary,
        }.get(name)
        if teller is not None:
            teller(event)
        elif name not in ("start", "tick"):
            self.others[name] = self.others.get(name, 0) + 1

    def _free_form(self, event: Mapping[str, object]) -> None:
        fields = {k: v for k, v in event.items() if k not in ("event", "t_wall")}
        tables = {k: rows for k, v in fields.items() if (rows := _records(v)) is not None}
        parts = "; ".join(f"{key} {_brief(v)}" for key, v in fields.items() if key not in tables)
        if not parts and tables:
            parts = ", ".join(f"{key} {len(rows)}" for key, rows in tables.items())
        self.lines.append(f"{event['event']} ({_at(event)}): {parts or 'nothing recorded'}")
        for key, rows in tables.items():
            self.lines.extend(short_table(key, rows, self.width))

    def _plan(self, event: Mapping[str, object]) -> None:
        trust = event.get("trust") is not False
        if self.failures:
            count = len(self.failures)
            self.lines.append(
                f"replan excluding {count} rejected pair{'s' if count > 1 else ''}: "
                + ", ".join(self.failures)
            )
        if self.trust is True and not trust:
            self.lines.append(
                "ESCALATION: no trusted construction left; trust in the sensors "
                "dropped (shape score over the rejected pairs)"
            )
        self.trust = trust
        actions = event.get("actions")
        steps = actions if isinstance(actions, list) else []
        found = f"{len(steps)} actions" if steps else "NO PLAN found"
        self.lines.append(
            f"plan {event.get('n', '?')} ({_at(event)}): {found}, "
            f"{_trust(event.get('trust'))}, {_phi(event.get('phi'))}, "
            f"{event.get('expanded', '?')} nodes expanded, {_value(event.get('seconds', '?'))} s"
        )
        self.lines.extend(f"  {i:2d}. {step}" for i, step in enumerate(steps, start=1))

    def _attempt(self, event: Mapping[str, object]) -> None:
        pair = f"{event.get('action_part', '?')} + {event.get('handle', '?')}"
        outcome = str(event.get("outcome", "?"))
        t_sim = event.get("t_sim")
        sim = f", sim {t_sim:.2f} s" if isinstance(t_sim, int | float) else ""
        self.lines.append(
            f"attempt {event.get('n', '?')} ({_at(event)}{sim}): action part "
            f"{event.get('action_part', '?')}, handle {event.get('handle', '?')}, "
            f"{_phi(event.get('phi'))}, {_trust(event.get('trust'))}: "
            f"{outcome_words(outcome)}"
        )
        measured = event.get("measured")
        if isinstance(measured, dict) and measured:
            self.lines.append(
                "    measured: " + ", ".join(f"{k} {_brief(v, 3)}" for k, v in measured.items())
            )
        if outcome != "success":
            self.failures.append(pair)

    def _tree(self, event: Mapping[str, object]) -> None:
        self.trees += 1
        if self.trees > 1:
            self.lines.append(f"tree: new plan subtree swapped in at tick {event.get('tick')}")

    def _trajectory(self, event: Mapping[str, object]) -> None:
        duration = event.get("duration_s")
        seconds = float(duration) if isinstance(duration, int | float) else 0.0
        self.trajectories.setdefault(str(event.get("skill", "?")), []).append(seconds)

    def _summary(self, event: Mapping[str, object]) -> None:
        self.summary = event

    def ending(self, contents: TraceContents) -> list[str]:
        """Return the closing lines: trajectories, other events, summary and any incompleteness."""
        lines: list[str] = []
        if self.trajectories:
            parts = [f"{skill} {len(d)} ({sum(d):.2f} s)" for skill, d in self.trajectories.items()]
            lines.append("trajectories: " + ", ".join(parts))
        if self.others:
            lines.append("other events: " + ", ".join(f"{k} {n}" for k, n in self.others.items()))
        lines.extend(_summary_lines(self.summary))
        if contents.truncated_line is not None:
            lines.append(
                f"INCOMPLETE: line {contents.truncated_line} was cut short (skipped); "
                "the run was interrupted while writing"
            )
        return lines


def _summary_lines(summary: Mapping[str, object] | None) -> list[str]:
    """Return the summary's lines, marking an incomplete or aborted run."""
    if summary is None:
        return [
            "INCOMPLETE: the trace ends without a summary (the run crashed, was killed "
            "or is still running)"
        ]
    success = summary.get("success")
    verdict = "SUCCESS" if success is True else ("FAILED" if success is False else "no result")
    stats = ", ".join(
        label.format(_value(summary[key]))
        for key, label in (
            ("failed_attempts", "{} failed attempts"),
            ("nodes_expanded", "{} nodes expanded"),
            ("wall_s", "wall {} s"),
            ("sim_s", "sim {} s"),
        )
        if key in summary
    )
    reason = summary.get("reason")
    lines = [
        f"summary: {verdict}" + (f" ({reason})" if reason else "") + (f"; {stats}" if stats else "")
    ]
    if summary.get("aborted") is True or "abort" in str(reason or "").lower():
        lines.append("ABORTED: the run was stopped before it finished")
    if summary.get("complete") is False:
        lines.append(
            f"INCOMPLETE: the run stopped early: {summary.get('error', 'no reason given')}"
        )
    return lines
