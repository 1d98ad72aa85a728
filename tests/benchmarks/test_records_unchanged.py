"""The stored case records are what the current code computes, and the comparison itself."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from benchmarks.records_unchanged import (
    REPO,
    RESULTS,
    compare,
    first_difference,
    retired_suite,
    without_wall_clock,
)
from tests.conftest import SHARED_DATA
from toolsmith.executive.cli.main import main

SCORES = SHARED_DATA / "robogyver" / "scores"
PDDL = SHARED_DATA / "robogyver" / "pddl"


def test_wall_clock_fields_are_left_out_at_any_depth() -> None:
    case = {"case": "a", "wall_s": 3.0, "attempts": [{"phi": 1.0, "seconds": 0.1}]}
    assert without_wall_clock(case) == {"case": "a", "attempts": [{"phi": 1.0}]}


def test_the_first_difference_is_named_by_its_path() -> None:
    stored = {"attempts": [{"phi": 1.0}, {"phi": 2.0}], "success": True}
    assert first_difference(stored, stored) is None
    changed = {"attempts": [{"phi": 1.0}, {"phi": 2.5}], "success": True}
    assert first_difference(stored, changed) == ".attempts[1].phi (2.0 stored, 2.5 now)"
    assert "only in stored" in str(first_difference(stored, {"attempts": stored["attempts"]}))


def test_compare_counts_identical_differing_missing_and_extra() -> None:
    stored = [{"case": "a", "config": "h", "x": 1}, {"case": "b", "config": "h", "x": 1}]
    now = [{"case": "a", "config": "h", "x": 1, "wall_s": 9}, {"case": "c", "config": "h"}]
    result = compare(stored, now)
    assert (result["compared"], result["identical"]) == (1, 1)
    assert result["missing_now"] == ["b h"] and result["extra_now"] == ["c h"]
    result = compare(stored, [{"case": "a", "config": "h", "x": 2}])
    assert result["differing"] == {"a h": ".x (1 stored, 2 now)"}


@pytest.mark.skipif(not SCORES.is_dir(), reason="../shared/data/robogyver is absent")
def test_real_benchmark_cases_match_the_stored_records(tmp_path: Path) -> None:
    """The first case of each tool of ``real_60_sets.json``, run again with FS+H."""
    sets = tmp_path / "sets"
    assert main(["bench", "sets", "--scores", str(SCORES), "--out", str(sets),
                 "--per-tool", "10", "--seed", "0"]) == 0  # fmt: skip
    chosen = tmp_path / "chosen"
    for folder in sorted(p for p in sets.iterdir() if p.is_dir()):
        (chosen / folder.name).mkdir(parents=True)
        shutil.copy(folder / f"{folder.name}_00.json", chosen / folder.name)
    out = tmp_path / "now.json"
    assert main(["bench", "real", "--sets", str(chosen), "--pddl", str(PDDL),
                 "--scores", str(SCORES), "--config", "fs+h", "--out", str(out)]) == 0  # fmt: skip
    now = json.loads(out.read_text(encoding="utf-8"))["cases"]
    stored = json.loads((RESULTS / "real_60_sets.json").read_text(encoding="utf-8"))["cases"]
    result = compare([c for c in stored if c["config"] == "fs+h"], now)
    assert result["compared"] == 6 and result["extra_now"] == []
    assert result["differing"] == {}


def test_a_sweep_of_a_retired_suite_is_rerun_on_the_retired_folder() -> None:
    argv = ["bench", "sim", "--suite", "worlds/data/suites/paper-sim", "--config", "fs+h"]
    retired = {"options": {}, "cases": [{"case": "paper-sim-hit-00"}]}
    moved = retired_suite(argv, retired)
    assert moved[moved.index("--suite") + 1] == "worlds/data/suites/retired/paper-sim"
    assert Path(REPO / "worlds/data/suites/retired/paper-sim/manifest.json").is_file()
    built = {"options": {"seeds": 3}, "cases": [{"case": "paper-sim-hit-00-copy1"}]}
    assert retired_suite(argv, built) == argv
    assert retired_suite(argv, {"options": {}, "cases": [{"case": "x-copy0"}]}) == argv
    elsewhere = ["bench", "sim", "--suite", "/tmp/ps20", "--config", "fs+h"]
    assert retired_suite(elsewhere, retired) == elsewhere
    memo = [*argv, "--memo-from", "worlds/data/suites/adapt-sim"]
    assert retired_suite(memo, retired)[-1] == "worlds/data/suites/retired/adapt-sim"
