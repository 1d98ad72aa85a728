"""Tests of suite verification: pairs joined and used by physics, acceptance, files and resume."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from collections.abc import Set as AbstractSet
from pathlib import Path
from typing import Any

import pytest

from toolsmith.executive.cli.main import main
from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.scene_verification import (
    SETTLE_CHECK_S,
    PairOutcome,
    SceneVerification,
    rival_distractors,
    unseen_designated,
    verify_pair,
    verify_scene,
)
from toolsmith.executive.lab.suite_build import BuildConfig, BuildEvent, build_suite
from toolsmith.executive.lab.suite_manifest import SuiteManifest
from toolsmith.worlds.pose import Pose
from toolsmith.worlds.scenario import (
    Construction,
    PlacedObject,
    Scenario,
    ScenarioTask,
    load_scenario,
)
from toolsmith.worlds.suites import SUITES, SuiteSpec, scenario_json

HIT = load_scenario("woodworking-hit-nail")


def _hit_scene(objects: dict[str, tuple[float, float]], truth: Construction | None) -> Scenario:
    """The hit-nail task with only ``objects`` (name -> x, y) and ``truth`` designated."""
    placed = tuple(
        PlacedObject(name, Pose.from_xyz_yaw(x, y, 0.6, math.radians(0.0)))
        for name, (x, y) in objects.items()
    )
    return Scenario("tiny-hit", HIT.domain, HIT.task, placed, HIT.props, HIT.seed, truth=truth)


def _write(scene: Scenario, tmp_path: Path) -> Path:
    path = tmp_path / f"{scene.name}.json"
    path.write_text(json.dumps(scenario_json(scene)), encoding="utf-8")
    return path


def test_tiny_hit_scene_is_accepted_with_every_pair_recorded(tmp_path: Path) -> None:
    truth = Construction("metal_square", "wood_long_endPoint")
    scene = _hit_scene(
        {
            "metal_square": (0.5, 0.24),
            "wood_long_endPoint": (0.5, 0.42),
            "yellow_foam": (0.32, 0.08),
            "screwdriver_small": (0.55, 0.06),
        },
        truth,
    )
    seen: list[PairOutcome] = []
    result = verify_scene(scene, _write(scene, tmp_path), on_pair=seen.append)
    tried = {(o.action_part, o.handle): o for o in result.pairs}
    assert set(tried) == {
        ("metal_square", "wood_long_endPoint"),
        ("wood_long_endPoint", "metal_square"),
        ("yellow_foam", "screwdriver_small"),
    }
    assert result.pairs[0].construction == Construction("metal_square", "wood_long_endPoint", "hit")
    assert result.accepted, result.reason
    assert [o.outcome for o in result.pairs].count("success") == 1
    designated = tried[("metal_square", "wood_long_endPoint")]
    assert designated.kind == "magnetic"
    assert designated.measured["use.nail_depth_mm"] >= 5.0
    assert designated.measured["join.strength_n"] == pytest.approx(40.0)
    pierce = tried[("yellow_foam", "screwdriver_small")]
    assert pierce.kind == "pierce"
    assert pierce.outcome in ("attach_failed", "use_failed")
    assert seen == list(result.pairs)
    document = result.to_json()
    assert document["accepted"] is True
    assert sum(p["designated"] for p in document["pairs"]) == 1


def test_designated_pair_that_fails_rejects_the_scene_at_once(tmp_path: Path) -> None:
    scene = _hit_scene(
        {"metal_square": (0.5, 0.24), "wood_long_endPoint": (0.5, 0.42)},
        Construction("wood_long_endPoint", "metal_square"),
    )
    result = verify_scene(scene, _write(scene, tmp_path))
    assert not result.accepted
    assert len(result.pairs) == 1
    assert result.reason.startswith("designated pair ")


def _fake_verify(working: AbstractSet[tuple[str, ...]]) -> Callable[..., PairOutcome]:
    """A stand-in for physics: exactly the ``working`` pairs (as any tool, or as the named one)
    succeed; every call is remembered in ``verify.calls``."""
    calls: list[tuple[str, str, str]] = []

    def verify(
        scenario_file: str,
        action_part: str,
        handle: str,
        tool: str | None = None,
        settle_s: float = 0.0,
    ) -> PairOutcome:
        used = tool or "hit"
        calls.append((action_part, handle, used))
        ok = (action_part, handle) in working or (action_part, handle, used) in working
        outcome = "success" if ok else "attach_failed"
        return PairOutcome(action_part, handle, "magnetic", outcome, used, "fake", None, {}, 0.01)

    verify.calls = calls  # type: ignore[attr-defined]

    return verify


def test_scene_with_two_working_pairs_is_rejected(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    truth = Construction("metal_square", "wood_long_endPoint")
    scene = _hit_scene({"metal_square": (0.5, 0.24), "wood_long_endPoint": (0.5, 0.42)}, truth)
    working = {("metal_square", "wood_long_endPoint"), ("wood_long_endPoint", "metal_square")}
    monkeypatch.setattr(
        "toolsmith.executive.lab.scene_verification.verify_pair", _fake_verify(working)
    )
    result = verify_scene(scene, _write(scene, tmp_path))
    assert not result.accepted
    assert result.reason == "wood_long_endPoint on metal_square works too"


def _designated_only(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make every designated pair (each tool's built-in truth) the one that works (and seen:
    these tests are about the build's draws and files, not the camera)."""
    from toolsmith.worlds.suites import TOOL_SCENARIOS

    truths = set()
    for name in TOOL_SCENARIOS.values():
        truth = load_scenario(name).truth
        assert truth is not None
        truths.add((truth.action_part, truth.handle))
    monkeypatch.setattr(
        "toolsmith.executive.lab.scene_verification.verify_pair", _fake_verify(truths)
    )
    monkeypatch.setattr(
        "toolsmith.executive.lab.scene_verification.unseen_designated", lambda scenario: []
    )


def test_build_writes_scenes_verifications_manifest_and_resumes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _designated_only(monkeypatch)
    suite: SuiteSpec = SUITES["paper-sim"]
    config = BuildConfig(suite, ("hit", "flip"), 1, seed=3, out=tmp_path / "out")
    events: list[BuildEvent] = []
    manifest = build_suite(config, events.append)
    assert manifest.accepted == 2
    names = [e.scenario for e in manifest.scenes]
    assert names == ["paper-sim-hit-00", "paper-sim-flip-00"]
    for name in names:
        scene = load_scenario(tmp_path / "out" / f"{name}.json")
        assert len(scene.objects) == 10
        check = json.loads((tmp_path / "out" / f"{name}.verification.json").read_text())
        assert check["accepted"] and check["pairs"][0]["designated"]
    assert SuiteManifest.read(tmp_path / "out" / "manifest.json") == manifest
    again: list[BuildEvent] = []
    build_suite(config, again.append)
    assert [e.kind for e in again] == ["skipped", "skipped"]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--suite", "nope"], "unknown suite 'nope'"),
        (["--tools", "hit,saw"], "--tools: unknown saw"),
        (["--per-tool", "0"], "--per-tool must be >= 1"),
        (["--jobs", "0"], "--jobs: expected a whole number >= 1, got 0"),
    ],
)
def test_cli_bad_input_exits_2(
    extra: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    try:
        code = main(["suite", "build", "--out", str(tmp_path / "o"), *extra])
    except SystemExit as stopped:  # argparse's own check of a typed option
        code = stopped.code  # type: ignore[assignment]
    assert code == 2
    assert message in capsys.readouterr().err


def test_cli_builds_a_scene(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    _designated_only(monkeypatch)
    out = tmp_path / "o"
    code = main(["suite", "build", "--per-tool", "1", "--tools", "screw", "--out", str(out)])
    assert code == 0
    assert "1/1 scenes accepted" in capsys.readouterr().out
    assert (out / "paper-sim-screw-00.verification.json").is_file()


def _fasten_scene(truth: Construction) -> Scenario:
    """An adaptability (fasten: hit or screw) scene of two magnetic parts and the pliers."""
    base = _hit_scene(
        {"metal_square": (0.5, 0.24), "wood_long_endPoint": (0.5, 0.42), "pliers": (0.32, 0.1)},
        None,
    )
    task = ScenarioTask("fasten", "Fasten the block with a hammer or a screwdriver.")
    return Scenario("tiny-fasten", base.domain, task, base.objects, HIT.props, HIT.seed,
                    truth=truth)  # fmt: skip


def test_adapt_scene_tries_every_pair_as_both_tools(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    truth = Construction("metal_square", "pliers", "screw")
    scene = _fasten_scene(truth)
    fake = _fake_verify({("metal_square", "pliers", "screw")})
    monkeypatch.setattr("toolsmith.executive.lab.scene_verification.verify_pair", fake)
    result = verify_scene(scene, _write(scene, tmp_path))
    assert result.accepted, result.reason
    assert fake.calls[0] == ("metal_square", "pliers", "screw")  # type: ignore[attr-defined]
    tried = {(o.action_part, o.handle, o.tool) for o in result.pairs}
    assert ("metal_square", "pliers", "hit") in tried  # the designated pair as the other tool
    assert {tool for *_, tool in tried} == {"hit", "screw"}
    assert len(tried) == len(result.pairs)
    assert result.to_json()["designated"]["tool"] == "screw"


def test_adapt_scene_whose_pair_also_works_as_the_other_tool_is_rejected(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    scene = _fasten_scene(Construction("metal_square", "wood_long_endPoint", "screw"))
    monkeypatch.setattr(
        "toolsmith.executive.lab.scene_verification.verify_pair",
        _fake_verify({("metal_square", "wood_long_endPoint")}),
    )
    result = verify_scene(scene, _write(scene, tmp_path))
    assert not result.accepted
    assert result.reason == "metal_square on wood_long_endPoint works too (as the hit tool)"


def test_redraws_leave_out_the_rivals_distractors(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    scene = _hit_scene(
        {
            "metal_square": (0.5, 0.24),
            "wood_long_endPoint": (0.5, 0.42),
            "pliers": (0.32, 0.1),
            "coin": (0.6, 0.0),
        },
        Construction("metal_square", "wood_long_endPoint"),
    )
    working = {("metal_square", "wood_long_endPoint"), ("coin", "pliers"),
               ("metal_square", "pliers")}  # fmt: skip
    monkeypatch.setattr(
        "toolsmith.executive.lab.scene_verification.verify_pair", _fake_verify(working)
    )
    result = verify_scene(scene, _write(scene, tmp_path))
    assert not result.accepted
    # Whichever rivals ran: coin (a rival's part) and pliers (the handle of the designated
    # part's rival) are distractors to leave out; the designated parts never are.
    assert rival_distractors(result) <= {"coin", "pliers"}
    assert rival_distractors(result)
    every = SceneVerification(
        result.scenario, result.designated, result.pairs + tuple(
            PairOutcome(a, h, "grasp", "success", "hit", "fake", None) for a, h in
            (("coin", "pliers"), ("metal_square", "pliers"))
        ), False, "rivals", 0.0,
    )  # fmt: skip
    assert rival_distractors(every) == {"coin", "pliers"}


@pytest.mark.parametrize(
    ("action_part", "handle"),
    [("coin", "wood_long_endPoint"), ("metal_square", "screwdriver_small")],
)
def test_pairs_the_static_rules_rule_out_fail_in_the_join_skill_too(
    tmp_path: Path, action_part: str, handle: str
) -> None:
    """Why suite verification runs only attachable pairs: the rest fail the join anyway (a part
    without a magnet before the arm moves, a part that cannot be pierced with the tip blocked)."""
    from toolsmith.worlds.catalogue import load_catalogue
    from toolsmith.worlds.suites import can_attach

    catalogue = load_catalogue()
    assert not can_attach(catalogue.spec(action_part), catalogue.spec(handle))
    scene = _hit_scene(
        {action_part: (0.5, 0.24), handle: (0.5, 0.42)}, Construction(action_part, handle)
    )
    outcome = verify_pair(str(_write(scene, tmp_path)), action_part, handle)
    assert outcome.outcome == "attach_failed", outcome.join_reason


def test_a_draw_that_does_not_build_is_redrawn(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import toolsmith.executive.lab.scene_verification
    from toolsmith.worlds.errors import ScenarioError

    _designated_only(monkeypatch)
    fake = toolsmith.executive.lab.scene_verification.verify_pair
    calls = {"n": 0}

    def overlaps_once(*args: Any) -> PairOutcome:
        calls["n"] += 1
        if calls["n"] == 1:
            raise ScenarioError("x.json: objects[3] (coin): overlaps props[0] (rake_zone)")
        outcome: PairOutcome = fake(*args)
        return outcome

    monkeypatch.setattr("toolsmith.executive.lab.scene_verification.verify_pair", overlaps_once)
    config = BuildConfig(SUITES["paper-sim"], ("hit",), 1, seed=3, out=tmp_path / "out")
    events: list[BuildEvent] = []
    manifest = build_suite(config, events.append)
    assert manifest.accepted == 1
    assert manifest.scenes[0].attempts == 2
    rejected = [e.detail for e in events if e.kind == "rejected"]
    assert rejected == ["attempt 0: does not build: x.json: objects[3] (coin): overlaps "
                        "props[0] (rake_zone)"]  # fmt: skip


def test_a_scene_without_an_accepted_draw_is_recorded_and_skipped_on_resume(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(
        "toolsmith.executive.lab.scene_verification.verify_pair", _fake_verify(set())
    )
    monkeypatch.setattr(
        "toolsmith.executive.lab.scene_verification.unseen_designated", lambda scenario: []
    )
    out = tmp_path / "out"
    config = BuildConfig(SUITES["paper-sim"], ("hit",), 1, seed=3, out=out, max_attempts=2)
    manifest = build_suite(config)
    assert manifest.accepted == 0
    record = json.loads((out / "paper-sim-hit-00.rejected.json").read_text())
    assert not (out / ".work").exists()  # no draft left behind
    assert len(record["rejections"]) == 2
    assert record["rejections"][0].startswith("attempt 0: designated pair attach_failed")
    events: list[BuildEvent] = []
    again = build_suite(config, events.append)
    assert [e.kind for e in events] == ["skipped"]
    assert again.scenes[0].attempts == 2 and not again.scenes[0].accepted
    more: list[BuildEvent] = []
    build_suite(dataclasses.replace(config, max_attempts=3), more.append)
    assert [e.detail for e in more if e.kind == "rejected"] == [
        "attempt 2: designated pair attach_failed: fake"
    ]
    _designated_only(monkeypatch)
    accepted = build_suite(dataclasses.replace(config, max_attempts=4))
    assert accepted.accepted == 1 and accepted.scenes[0].attempts == 4
    assert not (out / "paper-sim-hit-00.rejected.json").exists()


def test_a_designated_pair_that_fails_once_the_world_settled_rejects_the_scene(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    truth = Construction("metal_square", "wood_long_endPoint")
    scene = _hit_scene({"metal_square": (0.5, 0.24), "wood_long_endPoint": (0.5, 0.42)}, truth)
    settles: list[float] = []

    def fragile(
        scenario_file: str,
        action_part: str,
        handle: str,
        tool: str | None = None,
        settle_s: float = 0.0,
    ) -> PairOutcome:
        settles.append(settle_s)
        outcome = "success" if settle_s == 0.0 else "use_failed"
        return PairOutcome(action_part, handle, "magnetic", outcome, tool or "hit", "ok", "bent")

    monkeypatch.setattr("toolsmith.executive.lab.scene_verification.verify_pair", fragile)
    result = verify_scene(scene, _write(scene, tmp_path))
    assert not result.accepted
    assert settles == [0.0, SETTLE_CHECK_S]
    assert result.reason == "designated pair use_failed after the world settled 10 s: bent"
    assert result.to_json()["settled"]["outcome"] == "use_failed"
    assert result.to_json()["settled"]["settle_s"] == SETTLE_CHECK_S


def test_the_settled_check_runs_the_pair_in_a_world_left_idle(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from toolsmith.worlds.world import TIME_STEP_S, World

    steps: list[int] = []
    step = World.step

    def counted(self: World, n: int = 1) -> None:
        steps.append(n)
        step(self, n)

    monkeypatch.setattr(World, "step", counted)
    truth = Construction("metal_square", "wood_long_endPoint")
    scene = _hit_scene({"metal_square": (0.5, 0.24), "wood_long_endPoint": (0.5, 0.42)}, truth)
    path = str(_write(scene, tmp_path))
    settled = verify_pair(path, truth.action_part, truth.handle, settle_s=2.0)
    assert settled.outcome == "success", settled.use_reason or settled.join_reason
    assert round(2.0 / TIME_STEP_S) in steps


def test_a_scene_moved_aside_by_suite_verify_is_drawn_again(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _designated_only(monkeypatch)
    out = tmp_path / "out"
    config = BuildConfig(SUITES["paper-sim"], ("hit",), 1, seed=3, out=out)
    build_suite(config)
    scene, check = out / "paper-sim-hit-00.json", out / "paper-sim-hit-00.verification.json"
    scene.replace(out / "paper-sim-hit-00.stale.json")
    check.replace(out / "paper-sim-hit-00.verification.stale.json")
    manifest = build_suite(config)
    assert manifest.accepted == 1 and not manifest.scenes[0].resumed
    assert scene.is_file() and check.is_file()
    assert not list(out.glob("*.stale.json"))


def test_a_designated_part_the_camera_does_not_see_rejects_the_scene_before_physics(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """paper-sim-flip-01's second draw hid the metal square behind taller objects; the run
    never scored it. Such a scene is rejected without a join."""
    hidden = load_scenario(Path(__file__).parents[1] / "data" / "paper-sim-flip-01-v2.json")
    assert unseen_designated(hidden) == ["metal_square"]
    calls = _fake_verify(set())
    monkeypatch.setattr("toolsmith.executive.lab.scene_verification.verify_pair", calls)
    result = verify_scene(hidden, tmp_path / "unused.json")
    assert not result.accepted and result.pairs == ()
    assert result.reason == "designated metal_square not seen by the camera"
    assert calls.calls == []  # type: ignore[attr-defined]
    visible = load_scenario(Path(__file__).parents[3] / "worlds/data/suites/paper-sim/"
                            "paper-sim-hit-00.json")  # fmt: skip
    assert unseen_designated(visible) == []


def _held_by(folder: Path, suite: str, seed: int = 0) -> bytes:
    """Make ``folder`` hold suite ``suite``'s manifest (one scene); return the manifest's bytes."""
    folder.mkdir(parents=True)
    entry = {"scenario": f"{suite}-hit-00", "tool": "hit", "file": f"{suite}-hit-00.json"}
    manifest = {"suite": suite, "seed": seed, "scenes": [{**entry, "accepted": True}]}
    (folder / "manifest.json").write_text(json.dumps(manifest))
    return (folder / "manifest.json").read_bytes()


def test_building_into_another_suites_folder_is_refused_before_any_work(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def no_work(*args: object) -> None:
        raise AssertionError("a scene was built")

    monkeypatch.setattr("toolsmith.executive.lab.suite_build._build_scene", no_work)
    out = tmp_path / "paper"
    before = _held_by(out, "paper-sim")
    assert main(["suite", "build", "--suite", "adapt-sim", "--out", str(out)]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert err[-1] == (
        f"toolsmith: error: --out: {out} holds suite paper-sim, not adapt-sim "
        f"(see {out / 'manifest.json'}); give another --out folder"
    )
    assert not any(line.startswith("toolsmith") for line in err[:-1])  # one line of ours
    assert main(["suite", "build", "--seed", "3", "--out", str(out)]) == 2
    assert "holds suite paper-sim built with seed 0, not 3" in capsys.readouterr().err
    assert (out / "manifest.json").read_bytes() == before
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json"]
    config = BuildConfig(SUITES["adapt-sim"], ("fasten",), 1, seed=0, out=out)
    with pytest.raises(ExecutiveError, match="holds suite paper-sim, not adapt-sim"):
        build_suite(config)  # the library refuses as well
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "manifest.json").write_text("{")
    assert main(["suite", "build", "--out", str(broken)]) == 2
    assert "manifest.json: not JSON" in capsys.readouterr().err


def test_an_unfinished_build_is_resumed_only_with_its_own_suite_and_seed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    built: list[tuple[str, int]] = []

    def stopped(config: BuildConfig, tool: str, index: int, *args: object) -> None:
        built.append((tool, index))
        raise KeyboardInterrupt  # stopped before the manifest is written

    monkeypatch.setattr("toolsmith.executive.lab.suite_build._build_scene", stopped)
    out = tmp_path / "half"
    config = BuildConfig(SUITES["paper-sim"], ("hit",), 1, seed=0, out=out)
    with pytest.raises(KeyboardInterrupt):
        build_suite(config)
    assert not (out / "manifest.json").exists()
    with pytest.raises(ExecutiveError, match="unfinished build of suite paper-sim with seed 0"):
        build_suite(dataclasses.replace(config, seed=1))
    with pytest.raises(ExecutiveError, match="not adapt-sim with seed 0"):
        build_suite(BuildConfig(SUITES["adapt-sim"], ("fasten",), 1, seed=0, out=out))
    with pytest.raises(KeyboardInterrupt):
        build_suite(config)  # the same suite and seed resume
    assert built == [("hit", 0), ("hit", 0)]
