"""The report's PNG plots: rendered in memory, then written whole (the previous file kept)."""

from __future__ import annotations

import errno
from pathlib import Path

import pytest

from toolsmith.executive.lab.report import plot_paths
from toolsmith.executive.lab.report_plots import write_plots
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
