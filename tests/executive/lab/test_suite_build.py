"""Tests of suite builds: truth by physics over perturbed copies, acceptance, files and resume."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from toolsmith.executive.cli.main import main
from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.failures import CAUSES, failure_cause
from toolsmith.executive.lab.frozen_parameters import frozen_parameters
from toolsmith.executive.lab.scene_records import read_verification, write_verification
from toolsmith.executive.lab.scene_verification import (
    PairOutcome,
    verify_pair,
    verify_scene,
    works_needed,
)
from toolsmith.executive.lab.suite_build import BuildConfig, BuildEvent, build_suite
from toolsmith.executive.lab.suite_manifest import SuiteManifest
from toolsmith.planner.construction import Outcome
from toolsmith.worlds.catalogue import load_catalogue
from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.foreign import YCB_FOLDER
from toolsmith.worlds.pose import Pose
from toolsmith.worlds.scenario import (
    Construction,
    PlacedObject,
    Scenario,
    ScenarioTask,
    load_scenario,
)
from toolsmith.worlds.suites import (
    COPIES,
    COPY_JITTER_DEG,
    COPY_JITTER_M,
    SUITES,
    SuiteSpec,
    attachable_pairs,
    generate_scene,
    perturbed_copy,
    scenario_json,
)

HIT = load_scenario("woodworking-hit-nail")

TINY = SuiteSpec("tiny-sim", ("hit",), per_tool=1, objects=4, foreign=1)
"""A suite small enough to build by physics in a test: one hit scene of four objects."""

TINY_SEED = 32
"""A seed whose first draw of ``TINY`` is accepted (found by an offline search: 2 attachable
pairs, one of which works in all three copies), so that the build runs 6 trials."""

needs_ycb = pytest.mark.skipif(
    not YCB_FOLDER.is_dir(),
    reason=f"{YCB_FOLDER} (../shared/data/meshes/ycb) is absent: the seeded draws differ",
)


FOUR = {"metal_square": (0.5, 0.24), "wood_long_endPoint": (0.5, 0.42),
        "yellow_foam": (0.32, 0.08), "screwdriver_small": (0.55, 0.06)}  # fmt: skip
"""Four parts of a hit scene placed by hand: metal_square on wood_long_endPoint is a hammer."""


def _hit_scene(objects: dict[str, tuple[float, float]], name: str = "tiny-hit") -> Scenario:
    """The hit-nail task with only ``objects`` (name -> x, y, yaw 0) and no designated answer."""
    placed = tuple(
        PlacedObject(o, Pose.from_xyz_yaw(x, y, 0.6, 0.0)) for o, (x, y) in objects.items()
    )
    return Scenario(name, HIT.domain, HIT.task, placed, HIT.props, HIT.seed)


def _write(scene: Scenario, folder: Path) -> Path:
    path = folder / f"{scene.name}.json"
    path.write_text(json.dumps(scenario_json(scene)), encoding="utf-8")
    return path


def _copy_files(scene: Scenario, folder: Path) -> list[Path]:
    """Write the scene's :data:`COPIES` perturbed copies; return their files in copy order."""
    return [_write(perturbed_copy(scene, k), folder) for k in range(COPIES)]


Works = Callable[[str, str, str, int], bool]
"""Whether (action part, handle, tool, copy) succeeds, for :class:`FakePhysics`."""


class FakePhysics:
    """A stand-in for :func:`verify_pair`: ``works`` decides each trial; every call is kept."""

    def __init__(self, works: Works) -> None:
        self.works = works
        self.calls: list[tuple[str, str, str, int]] = []
        self.files: list[str] = []

    def __call__(
        self,
        scenario_file: str,
        action_part: str,
        handle: str,
        tool: str | None = None,
        settle_s: float = 0.0,
        copy: int = 0,
    ) -> PairOutcome:
        used = tool or "hit"
        self.calls.append((action_part, handle, used, copy))
        self.files.append(scenario_file)
        if self.works(action_part, handle, used, copy):
            outcome, use, depth = Outcome.SUCCESS, "nail_depth_mm 6.5: success", 6.5
        else:
            outcome, use, depth = Outcome.USE_FAILED, "nail_depth_mm 1.2 (needs >= 5): failure", 1.2
        return PairOutcome(action_part, handle, "magnetic", outcome, used, "held", use,
                           {"use.nail_depth_mm": depth}, 0.01, 9.0, copy)  # fmt: skip


def fake_physics(monkeypatch: pytest.MonkeyPatch, works: Works) -> FakePhysics:
    """Replace the physics of every trial by ``works``; return the stand-in."""
    fake = FakePhysics(works)
    monkeypatch.setattr("toolsmith.executive.lab.scene_verification.verify_pair", fake)
    return fake


def every_pair(part: str, handle: str, tool: str, copy: int) -> bool:
    """Every trial succeeds."""
    return True


def no_pair(part: str, handle: str, tool: str, copy: int) -> bool:
    """Every trial fails (its use falls short)."""
    return False


def _yaw_deg(pose: Pose) -> float:
    qx, qy, qz, qw = pose.quaternion
    return math.degrees(math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz)))


def test_a_tiny_hit_scene_gets_its_truth_from_every_pair_in_three_copies(tmp_path: Path) -> None:
    scene = _hit_scene(FOUR)
    files = _copy_files(scene, tmp_path)
    for k, file in enumerate(files):
        copy = load_scenario(file)
        assert copy.seed != scene.seed and copy.props == scene.props
        for moved, placed in zip(copy.objects, scene.objects, strict=True):
            assert moved.name == placed.name
            dx, dy, dz = (
                a - b for a, b in zip(moved.pose.position, placed.pose.position, strict=True)
            )
            assert max(abs(dx), abs(dy)) <= COPY_JITTER_M + 1e-4, (k, moved.name)
            assert dz == pytest.approx(0.0)
            assert abs(_yaw_deg(moved.pose)) <= COPY_JITTER_DEG + 0.01
    seen: list[PairOutcome] = []
    result = verify_scene(scene, files, on_pair=seen.append)
    assert result.accepted, result.reason
    assert result.copies == tuple(f.name for f in files)
    assert {p.construction for p in result.pairs} == {
        Construction("metal_square", "wood_long_endPoint", "hit"),
        Construction("wood_long_endPoint", "metal_square", "hit"),
        Construction("yellow_foam", "screwdriver_small", "hit"),
    }
    for pair in result.pairs:
        assert [t.copy for t in pair.trials] == [0, 1, 2]
        assert {t.construction for t in pair.trials} == {pair.construction}
        for trial in pair.trials:
            assert (trial.cause is None) == (trial.outcome == "success")
            assert trial.cause is None or trial.cause in CAUSES
    assert result.trials == 9
    # Copy by copy, every pair in pair order.
    assert seen == sorted((t for p in result.pairs for t in p.trials), key=lambda t: t.copy)
    (works,) = result.working
    assert works.construction == Construction("metal_square", "wood_long_endPoint", "hit")
    assert works.success_rate >= 2 / 3 and works.works
    for trial in works.trials:
        assert trial.kind == "magnetic"
        assert trial.measured["join.strength_n"] == pytest.approx(40.0)
        if trial.outcome == "success":
            assert trial.measured["use.nail_depth_mm"] >= 5.0
    pierce = next(p for p in result.pairs if p.construction.handle == "screwdriver_small")
    assert {t.kind for t in pierce.trials} == {"pierce"}
    assert not pierce.works
    document = result.to_json()
    assert document["accepted"] is True and document["works_min"] == 2
    assert [p["works"] for p in document["pairs"]] == [p.works for p in result.pairs]
    assert result.reason.startswith("1 of 3 pairs work; best metal_square on wood_long_endPoint")


def test_a_scene_where_no_pair_can_work_is_rejected_after_two_copies(tmp_path: Path) -> None:
    """A screwdriver's tip in foam drives no nail: after two failed copies, 2 of 3 is out of
    reach and the third copy is not run."""
    scene = _hit_scene({"yellow_foam": (0.32, 0.08), "screwdriver_small": (0.55, 0.06)})
    result = verify_scene(scene, _copy_files(scene, tmp_path))
    assert not result.accepted
    assert result.reason == "no pair works in 2 of 3 copies (1 tried)"
    (pair,) = result.pairs
    assert [t.copy for t in pair.trials] == [0, 1]
    assert all(t.outcome != "success" and t.cause in CAUSES for t in pair.trials)
    assert result.working == ()


def _two_magnets(tmp_path: Path) -> tuple[Scenario, list[Path]]:
    scene = _hit_scene({"metal_square": (0.5, 0.24), "wood_long_endPoint": (0.5, 0.42)})
    return scene, _copy_files(scene, tmp_path)


def test_a_pair_works_in_two_of_three_copies_and_every_rate_is_recorded(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    scene, files = _two_magnets(tmp_path)
    fake = fake_physics(monkeypatch, lambda part, handle, tool, copy: (
        copy != 1 if part == "metal_square" else copy == 2))  # fmt: skip
    result = verify_scene(scene, files)
    assert result.accepted, result.reason
    assert len(fake.calls) == 6  # each pair in each copy
    assert [c[3] for c in fake.calls] == [0, 0, 1, 1, 2, 2]
    assert fake.files == [str(files[k]) for k in (0, 0, 1, 1, 2, 2)]
    rates = {p.construction.action_part: (p.success_rate, p.works) for p in result.pairs}
    assert rates == {"metal_square": (2 / 3, True), "wood_long_endPoint": (1 / 3, False)}
    assert [p.construction.action_part for p in result.working] == ["metal_square"]
    works = next(p for p in result.pairs if p.works)
    assert [t.cause for t in works.trials] == [None, "use_short", None]
    assert result.reason == "1 of 2 pairs work; best metal_square on wood_long_endPoint (hit, 2/3)"


def test_the_scene_is_rejected_as_soon_as_no_pair_can_reach_two_successes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    scene, files = _two_magnets(tmp_path)
    fake = fake_physics(monkeypatch, no_pair)
    result = verify_scene(scene, files)
    assert not result.accepted
    assert [c[3] for c in fake.calls] == [0, 0, 1, 1]  # copy 2 cannot help any more
    assert all(len(p.trials) == 2 for p in result.pairs)
    # One success in copy 0 keeps the third copy needed, and the others run in it too.
    fake = fake_physics(monkeypatch, lambda part, handle, tool, copy: (
        part == "metal_square" and copy == 0))  # fmt: skip
    result = verify_scene(scene, files)
    assert not result.accepted
    assert result.reason == "no pair works in 2 of 3 copies (2 tried)"
    assert [c[3] for c in fake.calls] == [0, 0, 1, 1, 2, 2]


def test_a_scene_with_two_working_pairs_is_kept_with_both(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Rivals are part of the truth now: a scene is never rejected because more than one works."""
    scene, files = _two_magnets(tmp_path)
    fake_physics(monkeypatch, lambda part, handle, tool, copy: part == "metal_square" or copy > 0)
    result = verify_scene(scene, files)
    assert result.accepted
    assert [(p.construction.action_part, p.success_rate) for p in result.working] == [
        ("metal_square", 1.0), ("wood_long_endPoint", 2 / 3)]  # fmt: skip
    assert result.reason.startswith("2 of 2 pairs work; best metal_square")


def test_a_pool_gives_the_same_truth_as_running_here(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    scene, files = _two_magnets(tmp_path)
    fake_physics(monkeypatch, lambda part, handle, tool, copy: part == "metal_square" and copy != 1)
    here = verify_scene(scene, files)
    seen: list[PairOutcome] = []
    with ThreadPoolExecutor(2) as pool:
        pooled = verify_scene(scene, files, pool, seen.append)
    assert pooled.pairs == here.pairs and pooled.accepted and pooled.reason == here.reason
    assert [t.copy for t in seen] == [0, 0, 1, 1, 2, 2]


def test_a_scene_without_an_attachable_pair_runs_no_physics(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    scene = _hit_scene({"coin": (0.5, 0.24), "wood_long_endPoint": (0.5, 0.42)})
    fake = fake_physics(monkeypatch, every_pair)
    result = verify_scene(scene, _copy_files(scene, tmp_path))
    assert not result.accepted and result.pairs == () and fake.calls == []
    assert result.reason == "no pair the rules let attach"


def _fasten_scene() -> Scenario:
    """An adaptability (fasten: hit or screw) scene of two magnetic parts and the pliers."""
    base = _hit_scene(
        {"metal_square": (0.5, 0.24), "wood_long_endPoint": (0.5, 0.42), "pliers": (0.32, 0.1)}
    )
    task = ScenarioTask("fasten", "Fasten the block with a hammer or a screwdriver.")
    return dataclasses.replace(base, name="tiny-fasten", task=task)


def test_an_adapt_scene_tries_every_pair_as_both_tools_in_every_copy(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    scene = _fasten_scene()
    fake = fake_physics(monkeypatch, lambda part, handle, tool, copy: (
        (part, handle, tool) == ("metal_square", "pliers", "screw")))  # fmt: skip
    result = verify_scene(scene, _copy_files(scene, tmp_path))
    assert result.accepted, result.reason
    pairs = attachable_pairs(scene.object_names, load_catalogue())
    expected = [(c.action_part, c.handle, tool) for tool in ("hit", "screw") for c in pairs]
    assert len(expected) == 8  # two magnetic pairs and two pliers grasps, as either tool
    assert fake.calls == [(*c, k) for k in range(3) for c in expected]
    assert [p.construction for p in result.working] == [
        Construction("metal_square", "pliers", "screw")
    ]
    both = [p for p in result.pairs if p.construction.action_part == "metal_square"
            and p.construction.handle == "pliers"]  # fmt: skip
    assert sorted((str(p.construction.tool), p.success_rate) for p in both) == [
        ("hit", 0.0), ("screw", 1.0)]  # fmt: skip


@pytest.mark.parametrize(
    ("outcome", "reason", "sim_seconds", "cause"),
    [
        (Outcome.SUCCESS, "nail_depth_mm 7 (needs nail_depth_mm >= 5): success", 9.0, None),
        (Outcome.VETOED, "the operator said no", 0.0, "vetoed"),
        (Outcome.ATTACH_FAILED, "no magnet on coin", 0.0, "precheck"),
        (Outcome.ATTACH_FAILED, "the attempt stopped", 0.0, "precheck"),
        (Outcome.ATTACH_FAILED, "coin has no jaws", 1.0, "precheck"),
        (Outcome.ATTACH_FAILED, "cannot descend onto x: line collides near", 0.4, "reach"),
        (Outcome.ATTACH_FAILED, "grasping x: execution failed: did not settle", 2.0, "reach"),
        (Outcome.ATTACH_FAILED, "no grip on steel_bowl_small: fingers feel 0.0 N", 3.0, "grasp"),
        (Outcome.ATTACH_FAILED, "tip does not pierce metal (pressed with 10.3 N)", 5.7, "grasp"),
        (Outcome.USE_FAILED, "the head came apart from the handle", 6.0, "grasp"),
        (Outcome.USE_FAILED, "lifting: hand pose unreachable; nail_depth_mm 0", 5.9, "reach"),
        (Outcome.USE_FAILED, "nail_depth_mm 4.98 (needs >= 5): failure", 9.0, "use_short"),
    ],
)
def test_every_failed_trial_gets_its_cause(
    outcome: Outcome, reason: str, sim_seconds: float, cause: str | None
) -> None:
    assert failure_cause(outcome, reason, sim_seconds) == cause


def test_a_pair_works_in_two_of_three_copies_or_one_of_one() -> None:
    assert [works_needed(n) for n in (0, 1, 2, 3, 6)] == [1, 1, 2, 2, 4]


@pytest.mark.parametrize(
    ("action_part", "handle", "cause"),
    [("coin", "wood_long_endPoint", "precheck"), ("metal_square", "screwdriver_small", "grasp")],
)
def test_pairs_the_static_rules_rule_out_fail_in_the_join_skill_too(
    tmp_path: Path, action_part: str, handle: str, cause: str
) -> None:
    """Why suite verification runs only attachable pairs: the rest fail the join anyway (a part
    without a magnet before the arm moves, a part that cannot be pierced with the tip blocked)."""
    from toolsmith.worlds.suites import can_attach

    catalogue = load_catalogue()
    assert not can_attach(catalogue.spec(action_part), catalogue.spec(handle))
    scene = _hit_scene({action_part: (0.5, 0.24), handle: (0.5, 0.42)})
    outcome = verify_pair(str(_write(scene, tmp_path)), action_part, handle, copy=2)
    assert outcome.outcome == "attach_failed", outcome.join_reason
    assert outcome.cause == cause and outcome.copy == 2


def test_verify_pair_can_leave_the_world_idle_first(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from toolsmith.worlds.world import TIME_STEP_S, World

    steps: list[int] = []
    step = World.step

    def counted(self: World, n: int = 1) -> None:
        steps.append(n)
        step(self, n)

    monkeypatch.setattr(World, "step", counted)
    scene = _hit_scene({"metal_square": (0.5, 0.24), "wood_long_endPoint": (0.5, 0.42)})
    settled = verify_pair(str(_write(scene, tmp_path)), "metal_square", "wood_long_endPoint",
                          settle_s=2.0)  # fmt: skip
    assert settled.outcome == "success", settled.use_reason or settled.join_reason
    assert round(2.0 / TIME_STEP_S) in steps


def build_tiny(out: Path, events: list[BuildEvent] | None = None) -> SuiteManifest:
    """Build the ``TINY`` suite by physics into ``out`` (one scene, about 10 s)."""
    config = BuildConfig(TINY, TINY.tools, 1, seed=TINY_SEED, out=out)
    return build_suite(config, events.append if events is not None else None)


def _scene_files(name: str) -> list[str]:
    return sorted([f"{name}.json", f"{name}.verification.json",
                   *(f"{name}.copy{k}.json" for k in range(COPIES))])  # fmt: skip


@needs_ycb
def test_a_tiny_suite_is_built_by_physics_with_its_truth_and_resumes(tmp_path: Path) -> None:
    out = tmp_path / "tiny"
    events: list[BuildEvent] = []
    manifest = build_tiny(out, events)
    name = "tiny-sim-hit-00"
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["manifest.json", "parameters.json", *_scene_files(name)])  # fmt: skip
    assert manifest.accepted == 1 and SuiteManifest.read(out / "manifest.json") == manifest
    assert (manifest.suite, manifest.seed, manifest.objects) == ("tiny-sim", TINY_SEED, 4)
    (entry,) = manifest.scenes
    assert entry.attempts == 1 and entry.resumed is False  # the seed's first draw
    scene = load_scenario(out / f"{name}.json")
    assert scene.truth is None and len(scene.objects) == 4
    catalogue = load_catalogue()
    assert entry.objects is not None
    assert [(o.name, o.family) for o in entry.objects] == [
        (n, catalogue.spec(n).family) for n in scene.object_names]  # fmt: skip
    assert sum(o.family != "catalogue" for o in entry.objects) == TINY.foreign
    assert {o.family for o in entry.objects} <= {"catalogue", "ycb", "pybullet_data"}
    assert entry.copies == tuple(f"{name}.copy{k}.json" for k in range(COPIES))
    record = read_verification(out / f"{name}.verification.json")
    verification = record.verification
    assert verification.accepted and verification.copies == entry.copies
    assert record.attempt == 0
    pairs = attachable_pairs(scene.object_names, catalogue)
    assert [p.construction for p in verification.pairs] == [
        Construction(c.action_part, c.handle, "hit") for c in pairs]  # fmt: skip
    assert entry.pairs_tried == len(pairs)
    assert all([t.copy for t in p.trials] == [0, 1, 2] for p in verification.pairs)
    assert entry.working_pairs
    assert [(w.tool, w.action_part, w.handle, w.success_rate) for w in entry.working_pairs] == [
        (str(p.construction.tool), p.construction.action_part, p.construction.handle,
         round(p.success_rate, 4)) for p in verification.working]  # fmt: skip
    assert all(w.success_rate >= 2 / 3 for w in entry.working_pairs)
    for k, copy_name in enumerate(entry.copies):
        copy = load_scenario(out / copy_name)
        assert copy.object_names == scene.object_names and copy.seed != scene.seed, k
    assert [e.kind for e in events].count("pair") == verification.trials
    assert events[-1].kind == "scene"
    # The written verification is its owner's format: read and written again, the same bytes.
    again_file = tmp_path / "again.verification.json"
    write_verification(again_file, record)
    assert again_file.read_bytes() == (out / f"{name}.verification.json").read_bytes()
    held = json.loads((out / "parameters.json").read_text(encoding="utf-8"))
    assert held == json.loads(json.dumps(frozen_parameters()))
    resumed: list[BuildEvent] = []
    assert build_tiny(out, resumed).scenes == (dataclasses.replace(entry, resumed=True),)
    assert [e.kind for e in resumed] == ["skipped"]
    held["constants"]["toolsmith.worlds.suites"]["COPIES"] = 4
    (out / "parameters.json").write_text(json.dumps(held), encoding="utf-8")
    message = (
        r"--out: .* was built with other parameters \(constants\.toolsmith\.worlds\."
        r"suites\.COPIES was 4, is 3; see .*parameters\.json\): nothing may change"
    )
    with pytest.raises(ExecutiveError, match=message):
        build_tiny(out)


@needs_ycb
def test_a_draw_without_an_attachable_pair_is_rejected_without_physics(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    seed = 28  # its first draw of TINY has no attachable pair, its second one (found offline)
    catalogue = load_catalogue()
    first = generate_scene(TINY, "hit", 0, seed, 0, catalogue)
    second = generate_scene(TINY, "hit", 0, seed, 1, catalogue)
    assert not attachable_pairs(first.object_names, catalogue)
    assert len(attachable_pairs(second.object_names, catalogue)) == 1
    fake = fake_physics(monkeypatch, every_pair)
    events: list[BuildEvent] = []
    manifest = build_suite(BuildConfig(TINY, ("hit",), 1, seed, tmp_path / "o"), events.append)
    assert [e.detail for e in events if e.kind == "rejected"] == [
        "attempt 0: no pair the rules let attach"
    ]
    assert [c[3] for c in fake.calls] == [0, 1, 2]  # the second draw's one pair, per copy
    assert manifest.scenes[0].accepted and manifest.scenes[0].attempts == 2
    written = load_scenario(tmp_path / "o" / "tiny-sim-hit-00.json")
    assert written.object_names == second.object_names
    assert not (tmp_path / "o" / "tiny-sim-hit-00.rejected.json").exists()


def test_build_writes_scenes_verifications_manifest_and_resumes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    fake_physics(monkeypatch, every_pair)
    suite: SuiteSpec = SUITES["paper-sim"]
    config = BuildConfig(suite, ("hit", "flip"), 1, seed=3, out=tmp_path / "out")
    events: list[BuildEvent] = []
    manifest = build_suite(config, events.append)
    assert manifest.accepted == 2
    names = [e.scenario for e in manifest.scenes]
    assert names == ["paper-sim-hit-00", "paper-sim-flip-00"]
    for entry in manifest.scenes:
        scene = load_scenario(tmp_path / "out" / f"{entry.scenario}.json")
        assert len(scene.objects) == 10
        assert entry.objects is not None and len(entry.objects) == 10
        assert sum(o.family != "catalogue" for o in entry.objects) == 3
        check = json.loads((tmp_path / "out" / f"{entry.scenario}.verification.json").read_text())
        assert check["accepted"] and check["copies"] == list(entry.copies or ())
        assert entry.working_pairs is not None
        assert len(entry.working_pairs) == len(check["pairs"]) == entry.pairs_tried
        assert all(w.success_rate == 1.0 and w.tool == entry.tool for w in entry.working_pairs)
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
        (["--max-attempts", "0"], "--max-attempts must be >= 1"),
        (["--seed", "-1"], "--seed must be >= 0"),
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


def test_cli_exits_0_when_every_scene_is_accepted_1_when_not_and_2_when_parameters_changed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    fake_physics(monkeypatch, every_pair)
    out = tmp_path / "o"
    command = ["suite", "build", "--per-tool", "1", "--tools", "screw", "--out", str(out)]
    assert main(command) == 0
    assert "1/1 scenes accepted" in capsys.readouterr().out
    assert (out / "paper-sim-screw-00.verification.json").is_file()
    assert main(command) == 0  # resumed: the scene is skipped
    assert "1/1 scenes accepted" in capsys.readouterr().out
    held = json.loads((out / "parameters.json").read_text(encoding="utf-8"))
    prop = next(iter(held["props"]))
    held["props"][prop][next(iter(held["props"][prop]))] = "tuned"
    (out / "parameters.json").write_text(json.dumps(held), encoding="utf-8")
    assert main(command) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert "was built with other parameters (props." in err[-1]
    assert not any(line.startswith("toolsmith") for line in err[:-1])  # one line of ours
    fake_physics(monkeypatch, no_pair)
    none = tmp_path / "none"
    assert main(["suite", "build", "--per-tool", "1", "--tools", "screw", "--max-attempts", "1",
                 "--out", str(none)]) == 1  # fmt: skip
    assert "0/1 scenes accepted" in capsys.readouterr().out
    assert (none / "paper-sim-screw-00.rejected.json").is_file()
    assert not (none / "paper-sim-screw-00.json").exists()


def test_a_draw_that_does_not_build_is_redrawn(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    fake_physics(monkeypatch, every_pair)
    calls = {"n": 0}

    def no_clear_copy_once(scene: Scenario, copy: int) -> Scenario:
        calls["n"] += 1
        if calls["n"] == 1:
            raise ScenarioError(f"{scene.name}: no clear copy {copy} in 20 draws")
        return perturbed_copy(scene, copy)

    monkeypatch.setattr("toolsmith.executive.lab.suite_build.perturbed_copy", no_clear_copy_once)
    config = BuildConfig(SUITES["paper-sim"], ("hit",), 1, seed=3, out=tmp_path / "out")
    events: list[BuildEvent] = []
    manifest = build_suite(config, events.append)
    assert manifest.accepted == 1
    assert manifest.scenes[0].attempts == 2
    rejected = [e.detail for e in events if e.kind == "rejected"]
    assert rejected == ["attempt 0: does not build: paper-sim-hit-00: no clear copy 0 in 20 draws"]


def test_every_rejection_is_saved_at_once_so_an_interrupted_build_resumes_at_the_next_draw(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "out"
    config = BuildConfig(SUITES["paper-sim"], ("hit",), 1, seed=2, out=out)  # pairs in each draw
    rejected = {"seen": False}

    def interrupted(part: str, handle: str, tool: str, copy: int) -> bool:
        if rejected["seen"]:
            raise KeyboardInterrupt  # Ctrl-C during the second draw's physics
        return False

    def on_event(event: BuildEvent) -> None:
        rejected["seen"] = rejected["seen"] or event.kind == "rejected"

    fake_physics(monkeypatch, interrupted)
    with pytest.raises(KeyboardInterrupt):
        build_suite(config, on_event)
    record = json.loads((out / "paper-sim-hit-00.rejected.json").read_text(encoding="utf-8"))
    assert len(record["rejections"]) == 1
    assert record["rejections"][0].startswith("attempt 0: no pair works in 2 of 3 copies")
    assert not (out / "paper-sim-hit-00.json").exists() and (out / "parameters.json").is_file()
    fake = fake_physics(monkeypatch, every_pair)
    events: list[BuildEvent] = []
    manifest = build_suite(config, events.append)
    assert "rejected" not in [e.kind for e in events]  # attempt 0 is not drawn again
    assert manifest.scenes[0].accepted and manifest.scenes[0].attempts == 2
    assert read_verification(out / "paper-sim-hit-00.verification.json").attempt == 1
    second = generate_scene(SUITES["paper-sim"], "hit", 0, 2, 1)
    assert load_scenario(out / "paper-sim-hit-00.json").object_names == second.object_names
    pairs = attachable_pairs(second.object_names, load_catalogue())
    assert len(fake.calls) == COPIES * len(pairs)  # the second draw's pairs only, in each copy
    assert {Path(f).name for f in fake.files} == {f"paper-sim-hit-00.copy{k}.json" for k in
                                                  range(COPIES)}  # fmt: skip
    assert not (out / "paper-sim-hit-00.rejected.json").exists()


def test_a_scene_without_an_accepted_draw_is_recorded_and_skipped_on_resume(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    fake_physics(monkeypatch, no_pair)
    out = tmp_path / "out"
    config = BuildConfig(SUITES["paper-sim"], ("hit",), 1, seed=2, out=out, max_attempts=2)
    manifest = build_suite(config)
    assert manifest.accepted == 0
    record = json.loads((out / "paper-sim-hit-00.rejected.json").read_text())
    assert not (out / ".work").exists()  # no draft left behind
    assert len(record["rejections"]) == 2
    assert record["rejections"][0].startswith("attempt 0: no pair works in 2 of 3 copies")
    assert record["rejections"][1].startswith("attempt 1: no pair works in 2 of 3 copies")
    events: list[BuildEvent] = []
    again = build_suite(config, events.append)
    assert [e.kind for e in events] == ["skipped"]
    assert again.scenes[0].attempts == 2 and not again.scenes[0].accepted
    more: list[BuildEvent] = []
    build_suite(dataclasses.replace(config, max_attempts=3), more.append)
    assert [e.detail.split(":")[0] for e in more if e.kind == "rejected"] == ["attempt 2"]
    fake_physics(monkeypatch, every_pair)
    accepted = build_suite(dataclasses.replace(config, max_attempts=4))
    assert accepted.accepted == 1 and accepted.scenes[0].attempts == 4
    assert not (out / "paper-sim-hit-00.rejected.json").exists()


def test_a_scene_moved_aside_by_suite_verify_is_drawn_again(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    fake_physics(monkeypatch, every_pair)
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


def _held_by(folder: Path, suite: str, seed: int = 0) -> bytes:
    """Make ``folder`` hold suite ``suite``'s manifest (one scene); return the manifest's bytes."""
    folder.mkdir(parents=True)
    entry = {"scenario": f"{suite}-hit-00", "tool": "hit", "file": f"{suite}-hit-00.json"}
    manifest = {"suite": suite, "seed": seed, "scenes": [{**entry, "accepted": True}]}
    (folder / "manifest.json").write_text(json.dumps(manifest))
    return (folder / "manifest.json").read_bytes()


def _no_scene_built(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make building any scene fail the test: a refusal must come before any work."""

    def no_work(*args: object) -> None:
        raise AssertionError("a scene was built")

    monkeypatch.setattr("toolsmith.executive.lab.suite_build._build_scene", no_work)


def test_building_into_another_suites_folder_is_refused_before_any_work(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    _no_scene_built(monkeypatch)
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
    assert (out / "parameters.json").is_file()  # recorded before the first scene
    with pytest.raises(ExecutiveError, match="unfinished build of suite paper-sim with seed 0"):
        build_suite(dataclasses.replace(config, seed=1))
    with pytest.raises(ExecutiveError, match="not adapt-sim with seed 0"):
        build_suite(BuildConfig(SUITES["adapt-sim"], ("fasten",), 1, seed=0, out=out))
    with pytest.raises(KeyboardInterrupt):
        build_suite(config)  # the same suite and seed resume
    assert built == [("hit", 0), ("hit", 0)]


def test_a_smaller_build_of_the_same_suite_is_refused_before_it_drops_scenes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    _no_scene_built(monkeypatch)
    out = tmp_path / "paper"
    out.mkdir()
    scenes = [
        {"scenario": f"paper-sim-{tool}-{i:02d}", "tool": tool,
         "file": f"paper-sim-{tool}-{i:02d}.json", "accepted": True}
        for tool in ("hit", "screw") for i in range(2)
    ]  # fmt: skip
    manifest = {"suite": "paper-sim", "seed": 0, "tools": ["hit", "screw"], "per_tool": 2,
                "scenes": scenes}  # fmt: skip
    (out / "manifest.json").write_text(json.dumps(manifest))
    (out / "parameters.json").write_text("{}")
    before = (out / "manifest.json").read_bytes()
    argv = ["suite", "build", "--tools", "hit", "--per-tool", "1", "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err == (
        f"toolsmith: error: --out: {out} holds 4 scenes of suite paper-sim and this build "
        "(--tools hit --per-tool 1) would drop 3 of them from its manifest (first "
        "paper-sim-hit-01); build with --tools hit,screw --per-tool 2, or give another --out folder"
    )
    assert (out / "manifest.json").read_bytes() == before
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json", "parameters.json"]
    manifest.pop("tools"), manifest.pop("per_tool")  # a hand-written manifest
    (out / "manifest.json").write_text(json.dumps(manifest))
    assert main(argv) == 2
    assert (
        capsys.readouterr()
        .err.strip()
        .endswith(
            "(first paper-sim-hit-01); build the tools and scene counts it lists, or give another "
            "--out folder"
        )
    )
    # a build that keeps every listed scene goes on (and, here, reaches the first scene)
    bigger = BuildConfig(SUITES["paper-sim"], ("hit", "screw", "flip"), 2, seed=0, out=out)
    monkeypatch.setattr("toolsmith.executive.lab.suite_build.check_parameters", lambda *a: None)
    with pytest.raises(AssertionError, match="a scene was built"):
        build_suite(bigger)


def test_scenes_without_a_parameters_record_are_not_stamped_with_this_code(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    _no_scene_built(monkeypatch)
    out = tmp_path / "retired"
    _held_by(out, "paper-sim")
    (out / "paper-sim-hit-00.verification.json").write_text("{}")
    assert main(["suite", "build", "--tools", "hit", "--per-tool", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err == (
        f"toolsmith: error: --out: {out} holds verified scenes but no parameters.json, so "
        "nothing says which code built them; verify them under this code first (toolsmith "
        f"suite verify {out} --update --new-parameters) or give another --out folder"
    )
    assert not (out / "parameters.json").exists()
