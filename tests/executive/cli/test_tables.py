"""Tables at 80 columns: names wrap, every measurement is printed whole, no line is wider."""

from __future__ import annotations

import io
import json
import re
from collections.abc import Callable
from pathlib import Path

import pytest
from rich.console import Console

from toolsmith.executive.cli.bench import _print_summary, _print_tables, summary_rows
from toolsmith.executive.cli.run_view import attempts_table
from toolsmith.executive.cli.tables import TableData, column_groups, print_table, stdout_console
from toolsmith.planner.case_record import read_cases
from toolsmith.planner.construction import Construction, Outcome

ROOT = Path(__file__).resolve().parents[3]
RESULTS = ROOT / "benchmarks" / "results"


def _printed(width: int, draw: Callable[[Console], None]) -> str:
    console = Console(width=width, record=True, file=io.StringIO())
    draw(console)
    return console.export_text()


def _tokens(text: str) -> set[str]:
    return set(re.split(r"[\s│┃┏┓┗┛━─┡┩└┘┌┐╇╈┼|]+", text))


def test_bench_real_tables_at_80_columns_keep_every_measurement() -> None:
    results = json.loads((RESULTS / "real_12_sets_all_configs.json").read_text())
    configs = tuple(results["options"]["configs"])
    summary = results["summary"]
    records = list(read_cases(results["cases"], "real_12_sets_all_configs.json"))
    text = _printed(80, lambda c: _print_tables(summary, records, configs, c))
    assert max(len(line) for line in text.splitlines()) <= 80
    assert "…" not in text
    tokens = _tokens(text)
    for per_config in summary["domains"].values():
        for stats in per_config.values():
            assert f"{stats['mean_nodes_expanded']:.0f}" in tokens
            assert f"{stats['mean_failed_attempts']:.2f}" in tokens
    for name, stats in summary["configs"].items():
        assert name in tokens and f"{stats['mean_search_seconds']:.3f}" in tokens
        assert f"{stats['success']}/{stats['cases']}" in tokens
    for tool in summary["tools"]:
        assert tool in tokens


def test_bench_sim_table_at_80_columns(monkeypatch: pytest.MonkeyPatch) -> None:
    results = json.loads((RESULTS / "sim_paper.json").read_text())
    configs = tuple(results["options"]["configs"])
    records = list(read_cases(results["cases"], "sim_paper.json"))
    rows = summary_rows(records, configs)
    monkeypatch.setenv("COLUMNS", "80")
    console = Console(width=80, record=True, file=io.StringIO())
    monkeypatch.setattr("toolsmith.executive.cli.tables.stdout_console", lambda: console)
    _print_summary(records, configs)
    text = console.export_text()
    assert max(len(line) for line in text.splitlines()) <= 80
    tokens = _tokens(text)
    assert all(cell in tokens for row in rows for cell in row)


def test_a_long_name_wraps_and_the_measurements_stay_whole() -> None:
    table = TableData("t", ("case", "success", "failed attempts"))
    table.add_row("pancake_normal_spatula_long_handle_case_07", "12/12", "0.25")
    text = _printed(40, lambda c: print_table(c, table))
    assert "…" not in text and max(len(line) for line in text.splitlines()) <= 40
    assert {"12/12", "0.25"} <= _tokens(text)
    first_cells = [line.split("│")[1].strip() for line in text.splitlines() if line[0] == "│"]
    tables = len(list(column_groups(table, 40)))
    assert "".join(first_cells) == "pancake_normal_spatula_long_handle_case_07" * tables


def test_too_many_columns_are_split_into_tables_that_repeat_the_key() -> None:
    headers = tuple(f"config{i} nodes" for i in range(10))
    table = TableData("Table 1", ("domain", *headers))
    table.add_row("cooking", *(str(10_000 + i) for i in range(10)))
    groups = list(column_groups(table, 80))
    assert len(groups) > 1 and all(group[0] == 0 for group in groups)
    assert sorted({i for group in groups for i in group}) == list(range(11))
    text = _printed(80, lambda c: print_table(c, table))
    assert f"Table 1 (1 of {len(groups)})" in text
    assert {str(10_000 + i) for i in range(10)} <= _tokens(text)
    assert max(len(line) for line in text.splitlines()) <= 80


def test_the_attempts_table_fits_80_columns() -> None:
    from toolsmith.executive.behaviours.records import AttemptRecord

    built = Construction("squeegee", "wood_long_endPoint", "screwdriver_small", True, 0.123)
    attempts = (
        AttemptRecord(
            1,
            built,
            Outcome.USE_FAILED,
            "the squeegee left 42 % of the water on the table after three strokes",
        ),
    )
    text = _printed(80, lambda c: c.print(attempts_table(attempts)))
    assert "…" not in text and max(len(line) for line in text.splitlines()) <= 80
    assert {"use_failed", "0.123,"} <= _tokens(text)


def test_the_console_width_follows_columns_when_piped(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("COLUMNS", "97")
    assert stdout_console().width == 97


def test_table_data_checks_its_rows() -> None:
    with pytest.raises(ValueError, match="expected 2 cells, got 1"):
        TableData("t", ("a", "b")).add_row("x")
    with pytest.raises(ValueError, match=r"rows\[0\]: expected 2 cells"):
        TableData("t", ("a", "b"), [("x",)])


def test_a_closed_output_is_a_broken_pipe_not_rich_s_exit() -> None:
    import contextlib
    import os

    from toolsmith.executive.cli.tables import OutputConsole

    reader, writer = os.pipe()
    os.close(reader)
    stream = open(writer, "w", encoding="utf-8")  # noqa: SIM115  (closed below, pipe broken)
    console = OutputConsole(file=stream)
    with pytest.raises(BrokenPipeError):  # rich's own answer would be SystemExit(1)
        console.print("x" * 100_000)
    assert console.quiet
    with contextlib.suppress(BrokenPipeError):
        stream.close()
