"""Tests of ``suite verify``: a built suite's truth checked again by physics."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pytest
from test_suite_build import TINY, TINY_SEED, build_tiny, every_pair, fake_physics, no_pair

from toolsmith.executive.cli.main import main
from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.scene_records import read_verification
from toolsmith.executive.lab.suite_build import BuildConfig, build_suite
from toolsmith.executive.lab.suite_manifest import SuiteManifest
from toolsmith.executive.lab.suite_verify import reverify_suite, stored_outcomes
from toolsmith.worlds.catalogue import load_catalogue
from toolsmith.worlds.foreign import YCB_FOLDER
from toolsmith.worlds.suites import attachable_pairs, generate_scene

NAME = "tiny-sim-hit-00"

SHIPPED = Path(__file__).resolve().parents[3] / "worlds" / "data" / "suites" / "retired"
SHIPPED = SHIPPED / "paper-sim"


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tiny suite of ``test_suite_build``, built by physics once for this module."""
    if not YCB_FOLDER.is_dir():
        pytest.skip(f"{YCB_FOLDER} (../shared/data/meshes/ycb) is absent: the seeded draws differ")
    folder = tmp_path_factory.mktemp("built") / "tiny"
    build_tiny(folder)
    return folder


def _suite(built: Path, tmp_path: Path) -> Path:
    """A copy of the built tiny suite this test may change."""
    return Path(shutil.copytree(built, tmp_path / "suite"))


def test_a_built_suite_reproduces_every_stored_trial(built: Path, tmp_path: Path) -> None:
    folder = _suite(built, tmp_path)
    check = folder / f"{NAME}.verification.json"
    before = check.read_bytes()
    stored = read_verification(check).verification
    report = reverify_suite(folder)
    assert report["complete"] is True
    assert report["kept"] == 1 and report["rejected"] == [] and report["changed_pairs"] == 0
    (scene,) = report["scenes"]
    assert scene["scenario"] == NAME and scene["kept"] and scene["changed"] == []
    assert scene["trials"] == stored.trials == 3 * len(stored.pairs)
    assert (scene["pairs_tried"], scene["working"]) == (len(stored.pairs), len(stored.working))
    assert check.read_bytes() == before  # without --update nothing is rewritten


def test_a_changed_outcome_is_reported_and_update_rewrites_it(built: Path, tmp_path: Path) -> None:
    folder = _suite(built, tmp_path)
    check = folder / f"{NAME}.verification.json"
    document = json.loads(check.read_text(encoding="utf-8"))
    failing = document["pairs"][0]
    now = failing["trials"][1]["outcome"]
    # As if an older build had seen the other outcome once.
    before = "use_failed" if now == "success" else "success"
    failing["trials"][1]["outcome"] = before
    check.write_text(json.dumps(document), encoding="utf-8")
    report = reverify_suite(folder, update=True)
    assert report["kept"] == 1
    assert [(c["action_part"], c["handle"], c["tool"], c["copy"], c["before"], c["now"])
            for c in report["scenes"][0]["changed"]] == [
        (failing["action_part"], failing["handle"], "hit", 1, before, now)]  # fmt: skip
    rewritten = read_verification(check)
    assert rewritten.attempt == 0 and rewritten.scene_seconds == document["scene_seconds"]
    assert rewritten.verification.copies == tuple(document["copies"])
    trial = next(p for p in rewritten.verification.pairs
                 if p.construction.action_part == failing["action_part"]
                 and p.construction.handle == failing["handle"]).trials[1]  # fmt: skip
    assert trial.outcome == now and trial.copy == 1
    # Every trial is physics' again: the build's outcomes.
    built_file = built / f"{NAME}.verification.json"
    assert stored_outcomes(rewritten) == stored_outcomes(read_verification(built_file))
    # The manifest's truth is the rewritten verification's.
    entry = SuiteManifest.read(folder / "manifest.json").scenes[0]
    assert entry.working_pairs is not None
    assert [(w.action_part, w.handle, w.success_rate) for w in entry.working_pairs] == [
        (p.construction.action_part, p.construction.handle, round(p.success_rate, 4))
        for p in rewritten.verification.working
    ]


def test_a_missing_copy_is_named(built: Path, tmp_path: Path) -> None:
    folder = _suite(built, tmp_path)
    (folder / f"{NAME}.copy1.json").unlink()
    with pytest.raises(ExecutiveError, match=rf"{NAME}\.copy1\.json: no such file \(a copy"):
        reverify_suite(folder)


def test_a_scene_whose_truth_no_longer_holds_is_moved_aside_and_drawn_again(
    built: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    folder = _suite(built, tmp_path)
    stored = read_verification(folder / f"{NAME}.verification.json").verification
    fake_physics(monkeypatch, no_pair)  # as if a change to the skills broke every pair
    out = tmp_path / "report.json"
    assert main(["suite", "verify", str(folder), "--update", "--out", str(out)]) == 1
    printed = capsys.readouterr().out
    assert "0/1 scenes still accepted" in printed and f"no longer accepted: {NAME}" in printed
    report = json.loads(out.read_text(encoding="utf-8"))
    assert report["rejected"] == [NAME] and report["complete"] is True
    assert report["scenes"][0]["reason"] == (
        f"no pair works in 2 of 3 copies ({len(stored.pairs)} tried)"
    )
    # The working pairs' successes in copies 0 and 1 changed; copy 2 was not needed any more.
    changed = {(c["action_part"], c["handle"], c["copy"]) for c in report["scenes"][0]["changed"]}
    expected = {(p.construction.action_part, p.construction.handle, t.copy)
                for p in stored.pairs for t in p.trials
                if t.copy < 2 and t.outcome == "success"}  # fmt: skip
    assert expected and changed == expected
    assert not (folder / f"{NAME}.json").exists()
    assert not (folder / f"{NAME}.verification.json").exists()
    assert (folder / f"{NAME}.stale.json").is_file()
    assert (folder / f"{NAME}.verification.stale.json").is_file()
    manifest = SuiteManifest.read(folder / "manifest.json")
    assert not manifest.scenes[0].accepted and manifest.scenes[0].stale
    assert manifest.accepted == 0
    record = json.loads((folder / f"{NAME}.rejected.json").read_text(encoding="utf-8"))
    assert record["rejections"] == [
        f"attempt 0: no longer accepted by suite verify: {report['scenes'][0]['reason']}"
    ]
    fake_physics(monkeypatch, every_pair)
    rebuilt = build_suite(BuildConfig(TINY, TINY.tools, 1, seed=TINY_SEED, out=folder))
    # The next draw with an attachable pair is the scene now (draws without one are skipped).
    catalogue = load_catalogue()
    draws = [generate_scene(TINY, "hit", 0, TINY_SEED, a, catalogue) for a in range(8)]
    attempt = next(a for a in range(1, 8) if attachable_pairs(draws[a].object_names, catalogue))
    assert rebuilt.scenes[0].accepted and rebuilt.scenes[0].attempts == attempt + 1
    assert read_verification(folder / f"{NAME}.verification.json").attempt == attempt
    assert not list(folder.glob("*.stale.json"))


def test_a_retired_suites_scene_is_verified_in_its_own_file_as_copy_0(tmp_path: Path) -> None:
    """The fixed-pair suites have no copies: each pair was tried once in the scene itself."""
    name = "paper-sim-hit-02"  # two attachable pairs, the designated one works
    folder = tmp_path / "retired"
    folder.mkdir()
    for suffix in (".json", ".verification.json"):
        shutil.copy(SHIPPED / f"{name}{suffix}", folder / f"{name}{suffix}")
    entry = {"scenario": name, "tool": "hit", "file": f"{name}.json",
             "verification": f"{name}.verification.json", "accepted": True}  # fmt: skip
    (folder / "manifest.json").write_text(json.dumps({"scenes": [entry]}), encoding="utf-8")
    report = reverify_suite(folder, update=True)
    assert report["kept"] == 1 and report["changed_pairs"] == 0, report["scenes"][0]["changed"]
    assert report["scenes"][0]["trials"] == 2
    rewritten = read_verification(folder / f"{name}.verification.json")
    assert rewritten.verification.copies == (f"{name}.json",)
    assert [(str(p.construction), p.success_rate) for p in rewritten.verification.working] == [
        (str(p.construction), 1.0)
        for p in read_verification(SHIPPED / f"{name}.verification.json").verification.working
    ]
    document = json.loads((folder / f"{name}.verification.json").read_text(encoding="utf-8"))
    assert "designated" not in document and document["works_min"] == 1
    assert rewritten.attempt is not None  # the build's fields are kept
    assert reverify_suite(folder)["changed_pairs"] == 0  # and it reads as copy 0 again


def test_a_folder_without_a_manifest_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["suite", "verify", str(tmp_path)]) == 2
    assert "no manifest.json" in capsys.readouterr().err


def test_the_rejected_record_lets_the_build_go_on_from_the_next_draw() -> None:
    from toolsmith.executive.lab.scene_records import VerificationFile
    from toolsmith.executive.lab.scene_verification import SceneVerification
    from toolsmith.executive.lab.suite_verify import rejected_record

    copies = tuple(f"rake-07.copy{k}.json" for k in range(3))
    verification = SceneVerification("rake-07", copies, (), True, "ok", 1.0)
    stored = VerificationFile(verification, attempt=2)
    record = rejected_record("rake-07", stored, "no pair works in 2 of 3 copies (4 tried)")
    assert record.rejections == (
        "attempt 0: rejected by the build that accepted attempt 2",
        "attempt 1: rejected by the build that accepted attempt 2",
        "attempt 2: no longer accepted by suite verify: no pair works in 2 of 3 copies (4 tried)",
    )
    assert record.excluded == ()


def test_scenes_limits_the_check_and_names_an_unknown_scene(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    fake_physics(monkeypatch, every_pair)
    folder = tmp_path / "suite"
    build_suite(BuildConfig(TINY, TINY.tools, 1, seed=TINY_SEED, out=folder))
    assert reverify_suite(folder, only=frozenset())["scenes"] == []
    assert [s["scenario"] for s in reverify_suite(folder, only=frozenset({NAME}))["scenes"]] == [
        NAME
    ]
    assert main(["suite", "verify", str(folder), "--scenes", f"{NAME},tiny-sim-hit-99"]) == 2
    assert "--scenes: not accepted scenes of" in capsys.readouterr().err


def _built_under_other_parameters(built: Path, tmp_path: Path) -> tuple[Path, dict[str, Any]]:
    """A copy of the built suite whose parameters.json records another nail threshold."""
    folder = _suite(built, tmp_path)
    parameters = json.loads((folder / "parameters.json").read_text(encoding="utf-8"))
    parameters["props"]["nail"]["depth_threshold_mm"] = 4.0
    (folder / "parameters.json").write_text(json.dumps(parameters), encoding="utf-8")
    return folder, parameters


def test_update_refuses_to_rewrite_a_truth_built_under_other_parameters(
    built: Path, tmp_path: Path
) -> None:
    folder, _ = _built_under_other_parameters(built, tmp_path)
    check = folder / f"{NAME}.verification.json"
    before = check.read_bytes()
    with pytest.raises(ExecutiveError, match=r"props\.nail\.depth_threshold_mm.*--update would"):
        reverify_suite(folder, update=True)
    assert check.read_bytes() == before


def test_update_refuses_a_fault_suite_whose_truth_is_its_sources(
    built: Path, tmp_path: Path
) -> None:
    folder = _suite(built, tmp_path)
    manifest = json.loads((folder / "manifest.json").read_text(encoding="utf-8"))
    manifest["source_suite"] = "tiny"
    (folder / "manifest.json").write_text(json.dumps(manifest), encoding="utf-8")
    with pytest.raises(ExecutiveError, match=r"derived from tiny \(suite faults\): verify"):
        reverify_suite(folder, update=True)


def test_new_parameters_verify_the_whole_suite_and_record_the_code_that_did(
    built: Path, tmp_path: Path
) -> None:
    from toolsmith.executive.lab.frozen_parameters import frozen_parameters

    folder, old = _built_under_other_parameters(built, tmp_path)
    with pytest.raises(ExecutiveError, match="not some --scenes"):
        reverify_suite(folder, update=True, only=frozenset({NAME}), new_parameters=True)
    with pytest.raises(ExecutiveError, match="only with --update"):
        reverify_suite(folder, new_parameters=True)
    report = reverify_suite(folder, update=True, new_parameters=True)
    assert report["complete"] and report["kept"] == 1
    now = json.loads((folder / "parameters.json").read_text(encoding="utf-8"))
    assert now["props"] == json.loads(json.dumps(frozen_parameters()["props"]))
    (replaced,) = now["history"]
    assert replaced["parameters"] == old and replaced["by"].endswith("--new-parameters")
    assert "updating" not in now  # every scene was verified under them
    # Now the folder's parameters are this code's: a plain --update is allowed again.
    assert reverify_suite(folder, update=True)["changed_pairs"] == 0


def test_an_interrupted_new_parameters_update_is_recorded_and_refused_until_it_is_redone(
    built: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import toolsmith.executive.lab.suite_verify as suite_verify
    from toolsmith.executive.lab.frozen_parameters import check_parameters, frozen_parameters

    folder, old = _built_under_other_parameters(built, tmp_path)
    real = suite_verify._reverify_scene

    def stopped(*args: Any, **kwargs: Any) -> Any:
        raise KeyboardInterrupt  # as a Ctrl-C in the first scene

    monkeypatch.setattr(suite_verify, "_reverify_scene", stopped)
    with pytest.raises(KeyboardInterrupt):
        reverify_suite(folder, update=True, new_parameters=True)
    held = json.loads((folder / "parameters.json").read_text(encoding="utf-8"))
    assert held["updating"]  # the record says the new parameters did not write everything yet
    with pytest.raises(ExecutiveError, match=r"did not finish.*--update --new-parameters again"):
        check_parameters(folder, frozen_parameters())  # what a build and --update check
    with pytest.raises(ExecutiveError, match="did not finish"):
        reverify_suite(folder, update=True)
    from toolsmith.executive.lab.bench_sim import list_scenes

    with pytest.raises(ExecutiveError, match=r"--suite: .*did not finish"):
        list_scenes(folder)  # bench sim, suite faults and memo read the suite through it
    monkeypatch.setattr(suite_verify, "_reverify_scene", real)
    assert reverify_suite(folder)["complete"]  # looking (without --update) is allowed
    assert reverify_suite(folder, update=True, new_parameters=True)["kept"] == 1
    now = json.loads((folder / "parameters.json").read_text(encoding="utf-8"))
    assert "updating" not in now
    (replaced,) = now["history"]  # the unfinished record is not kept as a version of its own
    assert replaced["parameters"] == old
