"""``toolsmith report`` from the command line: a glob over benchmarks/results/, the default out."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from toolsmith.executive.cli.main import build_parser, main

RESULTS = Path(__file__).resolve().parents[3] / "benchmarks" / "results"


def test_a_file_that_is_no_results_file_is_named_and_skipped(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    files = [RESULTS / "sim_paper.json", RESULTS / "planner.json", RESULTS / "run.json"]
    out = tmp_path / "r.md"
    assert main(["report", *map(str, files), "--out", str(out)]) == 0
    captured = capsys.readouterr()
    skipped = captured.err.strip().splitlines()
    assert len(skipped) == 2
    assert "planner.json" in skipped[0] and "run.json" in skipped[1]
    assert all(
        line.startswith("toolsmith: skipping a file that is not a results") for line in skipped
    )
    assert "from" not in captured.out  # one results file: the one-file report
    assert "fs+h" in out.read_text()


def test_no_results_file_at_all_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    files = [RESULTS / "planner.json", RESULTS / "run.json"]
    assert main(["report", *map(str, files), "--out", str(tmp_path / "r.md")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "none of the 2 files is a results file" in err and "planner.json" in err
    assert not (tmp_path / "r.md").exists()


def test_the_default_report_goes_to_the_current_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    assert build_parser().parse_args(["report", "x.json"]).out == "report.md"
    shutil.copy(RESULTS / "sim_bench_sample.json", tmp_path / "sample.json")
    monkeypatch.chdir(tmp_path)
    assert main(["report", "sample.json"]) == 0
    assert (tmp_path / "report.md").is_file() and not (tmp_path / "docs").exists()
    assert "wrote report.md" in capsys.readouterr().out


def test_a_title_prefix_names_every_section_and_its_plots(tmp_path: Path) -> None:
    files = [RESULTS / "sim_paper_fsh.json", RESULTS / "sim_adapt.json"]
    out = tmp_path / "r.md"
    assert main(["report", *map(str, files), "--title-prefix", "retired", "--out", str(out)]) == 0
    text = out.read_text()
    assert "## retired paper-sim" in text and "## retired adapt-sim" in text
    assert "**retired paper-sim**" in text
    assert (tmp_path / "r_retired-paper-sim_failed_attempts.png").is_file()
