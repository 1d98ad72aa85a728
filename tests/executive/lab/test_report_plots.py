"""The report's PNG plots: rendered in memory, then written whole (the previous file kept)."""

from __future__ import annotations

import errno
from pathlib import Path

import pytest

from toolsmith.executive.lab.report import plot_paths
from toolsmith.executive.lab.report_plots import budget_band, write_plots
from toolsmith.planner.case_record import CaseRecord
from toolsmith.worlds import files as files_module
from toolsmith.worlds.errors import FileAccessError


def _cases() -> list[CaseRecord]:
    fields = {
        "tool": "flip",
        "domain": "cooking",
        "case": "flip_00",
        "status": "success",
        "plan_length": 5,
        "search_seconds": 0.5,
        "attempts": [],
        "trusted_success": False,
    }
    runs = [("fs+h", True, 0, 10), ("h", False, 2, 90)]
    return [
        CaseRecord.from_json(
            {**fields, "config": c, "success": s, "failed_attempts": f, "nodes_expanded": n},
            f"cases[{i}]",
        )
        for i, (c, s, f, n) in enumerate(runs)
    ]


def test_three_pngs_are_written_and_every_figure_is_closed(tmp_path: Path) -> None:
    import matplotlib.pyplot as plt

    plots = plot_paths(tmp_path / "r.md")
    write_plots(_cases(), plots)
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in plots.values())
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in plots.values())
    assert plt.get_fignums() == []


def test_a_full_disk_keeps_the_previous_plot_and_leaves_no_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import matplotlib.pyplot as plt

    plots = plot_paths(tmp_path / "r.md")
    first = plots["failed_attempts"]
    first.write_bytes(b"the previous plot")

    def full_disk(*args: object) -> int:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(files_module.os, "write", full_disk)
    with pytest.raises(FileAccessError, match=r"r_failed_attempts\.png: the disk is full.*kept"):
        write_plots(_cases(), plots)
    assert first.read_bytes() == b"the previous plot"
    assert [p.name for p in tmp_path.iterdir()] == [first.name]
    assert plt.get_fignums() == []


def test_the_budget_band_is_the_interval_over_scenes_of_the_solved_fraction() -> None:
    fields = {"tool": "flip", "domain": "cooking", "status": "success", "plan_length": 5,
              "search_seconds": 0.5, "attempts": [], "trusted_success": False,
              "config": "fs+h", "nodes_expanded": 3}  # fmt: skip
    runs = [("flip_00-copy0", True, 0), ("flip_00-copy1", True, 2), ("flip_01-copy0", False, 3)]
    cases = [
        CaseRecord.from_json({**fields, "case": n, "success": s, "failed_attempts": f}, f"c[{i}]")
        for i, (n, s, f) in enumerate(runs)
    ]
    band = budget_band(cases, "fs+h", 4)
    # Within 0: flip_00 solves one copy of two, flip_01 none; resampled, 0 to 1/2.
    assert band[0] == pytest.approx((0.0, 0.5))
    # Within 2 or 3: flip_00 solves both copies, flip_01 never (unsolved): 0 to 1.
    assert band[2] == band[3] == pytest.approx((0.0, 1.0))
