"""Tables that fit the terminal: names wrap, measurements are never cut.

A :class:`TableData` has key columns (names: a domain, a tool, a pair), which wrap and fold, and
measurement columns, which never wrap. When even that is too wide for the console, the
measurement columns are split over several tables, each repeating the key columns. The console
is rich's: the terminal's width, else ``COLUMNS``, else 80 columns when the output is piped.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

from rich.console import Console
from rich.table import Table
from rich.text import Text

KEY_WORD = 20
"""A word (a name) up to this long is never broken; a longer one folds."""

CELL_PADDING = 3
"""Columns a cell takes beyond its text: one space each side and a border."""


@dataclass(frozen=True)
class TableData:
    """A table's words, before rich lays it out.

    Attributes:
        title: The table's title.
        columns: The column headers.
        rows: The cells (rich markup), one tuple a row, as long as ``columns``.
        keys: How many leading columns name the row (they wrap; the others never do).
        wrap: Further columns that may wrap at spaces (free text such as a reason).
    """

    title: str
    columns: tuple[str, ...]
    rows: list[tuple[str, ...]] = field(default_factory=list)
    keys: int = 1
    wrap: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        if not 0 <= self.keys <= len(self.columns):
            raise ValueError(f"keys: expected 0..{len(self.columns)}, got {self.keys}")
        for i, row in enumerate(self.rows):
            if len(row) != len(self.columns):
                raise ValueError(f"rows[{i}]: expected {len(self.columns)} cells, got {len(row)}")

    def add_row(self, *cells: str) -> None:
        """Append a row of cells (rich markup).

        Raises:
            ValueError: The row has not one cell per column.
        """
        if len(cells) != len(self.columns):
            raise ValueError(f"expected {len(self.columns)} cells, got {len(cells)}")
        self.rows.append(tuple(cells))


def _wraps(data: TableData, index: int) -> bool:
    """Whether column ``index`` may wrap: a key column or one named in ``wrap``."""
    return index < data.keys or data.columns[index] in data.wrap


def _min_width(data: TableData, index: int) -> int:
    """Return the narrowest a column can be without cutting a word (a whole cell if no wrap)."""
    texts = [Text.from_markup(row[index]).plain for row in data.rows]
    texts.append(data.columns[index])
    if _wraps(data, index):
        # A wrapping column keeps words whole up to KEY_WORD, and folds only longer ones.
        return min(KEY_WORD, max((len(w) for t in texts for w in t.split()), default=1))
    return max(len(t) for t in texts)  # the header too: a column that never wraps


def to_rich(data: TableData, columns: Sequence[int] | None = None) -> Table:
    """Return the rich table of ``data`` (only ``columns``, by index, when given)."""
    chosen = list(range(len(data.columns))) if columns is None else list(columns)
    table = Table(title=data.title, title_justify="left")
    for i in chosen:
        wraps = _wraps(data, i)
        table.add_column(
            data.columns[i],
            justify="left" if wraps else "right",
            no_wrap=not wraps,
            overflow="fold",
            min_width=_min_width(data, i),
        )
    for row in data.rows:
        table.add_row(*(row[i] for i in chosen))
    return table


def column_groups(data: TableData, width: int) -> Iterator[list[int]]:
    """Yield the column indices of each table to print: the keys plus what fits in ``width``."""
    keys = list(range(data.keys))
    base = 1 + sum(_min_width(data, i) + CELL_PADDING for i in keys)
    group: list[int] = []
    used = base
    for i in range(data.keys, len(data.columns)):
        need = _min_width(data, i) + CELL_PADDING
        if group and used + need > width:
            yield keys + group
            group, used = [], base
        group.append(i)
        used += need
    if group or len(data.columns) == data.keys:
        yield keys + group


def print_table(console: Console, data: TableData) -> None:
    """Print ``data`` within the console's width, split over several tables when it must be."""
    groups = list(column_groups(data, console.width))
    for n, group in enumerate(groups, start=1):
        table = to_rich(data, group)
        if len(groups) > 1:
            table.title = f"{data.title} ({n} of {len(groups)})"
        console.print(table)


class OutputConsole(Console):
    """The command's output console: a closed stdout is a ``BrokenPipeError``, not an exit.

    rich answers a closed stdout with ``SystemExit(1)``; the entry answers a ``BrokenPipeError``
    with exit 141, the code of a command killed by the closed pipe, which ``pipefail`` sees.
    """

    def on_broken_pipe(self) -> None:
        """Stop printing and raise the ``BrokenPipeError`` the entry turns into exit 141."""
        self.quiet = True
        raise BrokenPipeError("the output was closed")


def stdout_console() -> Console:
    """Return the console of the command's output: the terminal's width, ``COLUMNS``, or 80."""
    return OutputConsole()
