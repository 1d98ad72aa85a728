"""Tests of ``suite verify``: a built suite's ground truth checked again by physics."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from toolsmith.executive.cli.main import main
from toolsmith.executive.lab.scene_verification import PairOutcome, verify_scene
from toolsmith.executive.lab.suite_manifest import SuiteManifest
from toolsmith.executive.lab.suite_verify import reverify_suite
from toolsmith.worlds.pose import Pose
from toolsmith.worlds.scenario import Construction, PlacedObject, Scenario, load_scenario
from toolsmith.worlds.suites import scenario_json

HIT = load_scenario("woodworking-hit-nail")


def _suite(folder: Path) -> Path:
    """Write a one-scene suite (two magnetic parts; the hammer works) verified by physics."""
    placed = tuple(
        PlacedObject(name, Pose.from_xyz_yaw(x, y, 0.6, math.radians(0.0)))
        for name, (x, y) in {"metal_square": (0.5, 0.24), "wood_long_endPoint": (0.5, 0.42)}.items()
    )
    truth = Construction("metal_square", "wood_long_endPoint")
    scene = Scenario("tiny-00", HIT.domain, HIT.task, placed, HIT.props, HIT.seed, truth=truth)
    folder.mkdir()
    scene_file = folder / "tiny-00.json"
    scene_file.write_text(json.dumps(scenario_json(scene)), encoding="utf-8")
    verification = verify_scene(scene, scene_file)
    assert verification.accepted, verification.reason
    document = {**verification.to_json(), "attempt": 3, "scene_seconds": 9.5}
    (folder / "tiny-00.verification.json").write_text(json.dumps(document), encoding="utf-8")
    entry = {"scenario": "tiny-00", "tool": "hit", "file": "tiny-00.json",
             "verification": "tiny-00.verification.json", "accepted": True}  # fmt: skip
    (folder / "manifest.json").write_text(json.dumps({"scenes": [entry]}), encoding="utf-8")
    return folder


def test_an_unchanged_suite_is_kept_and_a_changed_outcome_is_reported(tmp_path: Path) -> None:
    folder = _suite(tmp_path / "suite")
    report = reverify_suite(folder)
    assert report["kept"] == 1 and report["rejected"] == [] and report["changed_pairs"] == 0
    check = folder / "tiny-00.verification.json"
    stored = json.loads(check.read_text())
    stored["pairs"][1]["outcome"] = "success"  # as if an older build had seen the rival work
    check.write_text(json.dumps(stored))
    report = reverify_suite(folder, update=True)
    changed = report["scenes"][0]["changed"]
    assert [(c["action_part"], c["handle"], c["before"]) for c in changed] == [
        ("wood_long_endPoint", "metal_square", "success")
    ]
    assert changed[0]["now"] in ("attach_failed", "use_failed")
    assert report["kept"] == 1
    rewritten = json.loads(check.read_text())
    assert rewritten["pairs"][1]["outcome"] == changed[0]["now"]
    assert (rewritten["attempt"], rewritten["scene_seconds"]) == (3, 9.5)


def test_a_scene_whose_rival_works_now_is_rejected_and_moved_aside(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = _suite(tmp_path / "suite")

    def both_work(
        scenario_file: str,
        action_part: str,
        handle: str,
        tool: str | None = None,
        settle_s: float = 0.0,
    ) -> PairOutcome:
        return PairOutcome(action_part, handle, "magnetic", "success", tool or "hit", "ok", "ok")

    monkeypatch.setattr("toolsmith.executive.lab.scene_verification.verify_pair", both_work)
    out = tmp_path / "report.json"
    code = main(["suite", "verify", str(folder), "--update", "--out", str(out)])
    assert code == 1
    printed = capsys.readouterr().out
    assert "0/1 scenes still accepted" in printed and "no longer accepted: tiny-00" in printed
    report = json.loads(out.read_text())
    assert report["rejected"] == ["tiny-00"]
    assert report["scenes"][0]["reason"] == "wood_long_endPoint on metal_square works too"
    assert not (folder / "tiny-00.json").exists()
    assert (folder / "tiny-00.stale.json").is_file()
    assert (folder / "tiny-00.verification.stale.json").is_file()
    manifest = SuiteManifest.read(folder / "manifest.json")
    assert not manifest.scenes[0].accepted and manifest.scenes[0].stale
    assert manifest.accepted == 0
    record = json.loads((folder / "tiny-00.rejected.json").read_text())
    assert len(record["rejections"]) == 4  # the stored draw was attempt 3
    assert record["rejections"][3].startswith("attempt 3: no longer accepted by suite verify")
    assert record["excluded"] == []  # a hit scene leaves no rival out


def test_a_folder_without_a_manifest_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["suite", "verify", str(tmp_path)]) == 2
    assert "no manifest.json" in capsys.readouterr().err


def test_the_rejected_record_lets_the_build_go_on_from_the_next_draw() -> None:
    from toolsmith.executive.lab.scene_records import VerificationFile
    from toolsmith.executive.lab.scene_verification import SceneVerification
    from toolsmith.executive.lab.suite_verify import rejected_record
    from toolsmith.worlds.scenario import Construction

    verification = SceneVerification("rake-07", Construction("a", "b", "rake"), (), True, "ok", 1.0)
    stored = VerificationFile(verification, attempt=2, excluded_distractors=("disc",))
    record = rejected_record("rake-07", stored, "pizza on tongs works too", {"pizza"})
    assert len(record.rejections) == 3
    assert record.rejections[-1] == (
        "attempt 2: no longer accepted by suite verify: pizza on tongs works too"
    )
    assert record.excluded == ("disc", "pizza")


def test_scenes_limits_the_check_and_names_an_unknown_scene(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = _suite(tmp_path / "suite")
    assert reverify_suite(folder, only=frozenset())["scenes"] == []
    assert main(["suite", "verify", str(folder), "--scenes", "tiny-00,tiny-99"]) == 2
    assert "--scenes: not accepted scenes of" in capsys.readouterr().err
