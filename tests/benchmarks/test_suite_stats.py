"""Tests of ``benchmarks.suite_stats``: what a suite folder holds, built or being built."""

from __future__ import annotations

from pathlib import Path

import pytest

from benchmarks.suite_stats import summarise
from toolsmith.executive.lab.scene_records import (
    RejectedDraws,
    VerificationFile,
    write_rejected,
    write_verification,
)
from toolsmith.executive.lab.scene_verification import PairOutcome, PairTruth, SceneVerification
from toolsmith.planner.construction import Outcome
from toolsmith.worlds.scenario import Construction


def trial(pair: Construction, outcome: Outcome, reason: str, copy: int) -> PairOutcome:
    """One trial of ``pair`` in copy ``copy``."""
    use = reason if outcome is not Outcome.ATTACH_FAILED else None
    join = reason if outcome is Outcome.ATTACH_FAILED else "held"
    return PairOutcome(pair.action_part, pair.handle, "grasp", outcome, str(pair.tool), join, use,
                       {}, 1.0, 0.0 if "fit" in reason else 2.0, copy)  # fmt: skip


def test_a_folder_being_built_is_summarised_per_tool(tmp_path: Path) -> None:
    works = Construction("ycb_hammer", "tongs", "hit")
    fails = Construction("coin", "tongs", "hit")
    pairs = (
        PairTruth(works, tuple(trial(works, Outcome.SUCCESS, "ok", k) for k in range(3))),
        PairTruth(
            fails,
            tuple(
                trial(fails, Outcome.ATTACH_FAILED, "does not fit the jaws", k) for k in range(3)
            ),
        ),
    )
    copies = tuple(f"s-hit-00.copy{k}.json" for k in range(3))
    verification = SceneVerification("s-hit-00", copies, pairs, True, "1 of 2 pairs work", 6.0)
    rejected = ("attempt 0: no pair the rules let attach", "attempt 1: no pair works in 2 of 3")
    record = VerificationFile(verification, None, 2, 9.0, rejections=rejected)
    write_verification(tmp_path / "s-hit-00.verification.json", record)
    write_rejected(tmp_path / "s-hit-01.rejected.json",
                   RejectedDraws("s-hit-01", ("attempt 0: does not build: x",)))  # fmt: skip
    hit = summarise(tmp_path)["hit"]
    assert hit["accepted"] == 1 and hit["draws_per_accepted_median"] == 3
    assert hit["working_pairs_mean"] == 1.0 and hit["working_with_foreign"] == 1
    assert hit["trials"] == 6 and hit["causes"] == {"precheck": 3, "success": 3}
    assert hit["rejections"] == {"does_not_build": 1, "no_attachable_pair": 1, "no_working_pair": 1}
    assert hit["unfinished"] == 1 and hit["unfinished_rejections"] == 1


def test_the_command_writes_the_json_it_prints(tmp_path: Path, capsys: object) -> None:
    import json

    from benchmarks.suite_stats import main

    folder = tmp_path / "suite"
    folder.mkdir()
    write_rejected(folder / "s-hit-01.rejected.json",
                   RejectedDraws("s-hit-01", ("attempt 0: does not build: x",)))  # fmt: skip
    out = tmp_path / "stats.json"
    assert main([str(folder), "--out", str(out)]) == 0
    written = json.loads(out.read_text(encoding="utf-8"))
    assert written["suite"] == str(folder) and written["tools"]["hit"]["unfinished"] == 1


def test_bad_outputs_and_folders_are_refused_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from benchmarks.suite_stats import main

    for argv, says in (
        ([str(tmp_path), "--out", str(tmp_path)], "is a folder; expected a file name"),
        ([str(tmp_path / "absent"), "--out", str(tmp_path / "s.json")], "absent: no such folder"),
        ([str(tmp_path), "--out", str(tmp_path / "s.json")], "not a suite folder"),
    ):
        with pytest.raises(SystemExit) as stopped:
            main(argv)
        assert stopped.value.code == 2
        assert says in capsys.readouterr().err
    assert not (tmp_path / "s.json").exists()
