"""Tests of sensor faults in the executive and of ``toolsmith suite faults``."""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
from pathlib import Path

import pytest

from toolsmith.executive.cli.main import main
from toolsmith.executive.lab.bench_sim import list_scenes
from toolsmith.executive.lab.suite_faults import (
    FAULTS_SUITE,
    check_faults,
    fault_candidates,
    fault_scene_name,
    lie_materials,
)
from toolsmith.executive.lab.suite_manifest import SuiteManifest
from toolsmith.executive.live_scores import load_components
from toolsmith.worlds.catalogue import load_catalogue
from toolsmith.worlds.materials import MATERIALS
from toolsmith.worlds.scenario import Construction, SensorFaults, builtin_scenarios, load_scenario
from toolsmith.worlds.spectrometer import LyingSpectrometer

_SCENES = {
    # name: (built-in scenario, objects kept); hit: a magnetic pair, squeegee: a screwdriver
    "tiny-hit-00": ("woodworking-hit-nail", ["metal_square", "wood_long_endPoint", "yellow_foam"]),
    "tiny-squeegee-00": ("cleaning-squeegee-pane", ["yellow_foam", "screwdriver_large"]),
}


def _tiny_suite(folder: Path) -> Path:
    """A built-suite folder of two small scenes from built-in scenarios, plus a rejected one.

    Each scene has one copy (itself, renamed), in which its built-in pair worked.
    """
    folder.mkdir()
    entries = []
    for name, (builtin, keep) in _SCENES.items():
        base = json.loads(builtin_scenarios()[builtin].read_text())
        data = {**base, "name": name, "objects": [o for o in base["objects"] if o["name"] in keep]}
        del data["truth"]
        (folder / f"{name}.json").write_text(json.dumps(data))
        (folder / f"{name}.copy0.json").write_text(json.dumps({**data, "name": f"{name}-copy0"}))
        pair = {**base["truth"], "tool": base["task"]["tool"]}
        trial = {"copy": 0, "outcome": "success", "cause": None, "kind": "grasp",
                 "join_reason": "held", "use_reason": "worked", "measured": {},
                 "seconds": 1.0, "sim_seconds": 1.0}  # fmt: skip
        check = {
            "scenario": name,
            "copies": [f"{name}.copy0.json"],
            "works_min": 1,
            "accepted": True,
            "reason": "1 of 1 pairs work",
            "seconds": 1.0,
            "pairs": [{**pair, "works": True, "success_rate": 1.0, "trials": [trial]}],
        }
        (folder / f"{name}.verification.json").write_text(json.dumps(check))
        entries.append(
            {
                "scenario": name,
                "tool": base["task"]["tool"],
                "file": f"{name}.json",
                "verification": f"{name}.verification.json",
                "accepted": True,
                "objects": [{"name": n, "family": "catalogue"} for n in keep],
                "working_pairs": [{**pair, "success_rate": 1.0}],
                "copies": [f"{name}.copy0.json"],
            }
        )
    entries.append({"scenario": "tiny-hit-01", "tool": "hit", "file": "x.json", "accepted": False})
    (folder / "manifest.json").write_text(json.dumps({"suite": "tiny", "scenes": entries}))
    return folder


@pytest.fixture(scope="module")
def tiny_suite(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _tiny_suite(tmp_path_factory.mktemp("suite") / "tiny")


@pytest.fixture(scope="module")
def faulted_suite(
    tiny_suite: Path, fast_models: Path, tmp_path_factory: pytest.TempPathFactory
) -> Path:
    out = tmp_path_factory.mktemp("faults") / "out"
    argv = ["suite", "faults", "--from", str(tiny_suite), "--out", str(out)]
    assert main([*argv, "--models", str(fast_models)]) == 0
    return out


def test_undeclared_magnets_are_declared_as_none_and_the_spectrometer_lies(
    fast_models: Path,
) -> None:
    from toolsmith.executive.behaviours.base import ExecutiveSettings, RunClock
    from toolsmith.executive.behaviours.robot import SimRobot, build_services
    from toolsmith.executive.operator import AutoApprove
    from toolsmith.executive.trace import NullTrace
    from toolsmith.worlds.world import World

    base = load_scenario("woodworking-hit-nail")
    faults = SensorFaults(
        spectra={"metal_square": "foam"}, undeclared_magnets=("wood_long_endPoint",)
    )
    components = load_components(fast_models)
    for scenario in (base, dataclasses.replace(base, faults=faults)):
        with World.create(scenario) as world:
            services = build_services(
                world, components, ExecutiveSettings(), AutoApprove(), NullTrace(), None, RunClock()
            )
            declared = services.magnets
            robot = services.robot
            assert isinstance(robot, SimRobot)
            spectrometer = robot.ctx.spectrometer
        stick = load_catalogue().spec("wood_long_endPoint")
        assert len(stick.magnets) > 0  # the world still has them; only the robot is not told
        assert declared["metal_square"] == len(load_catalogue().spec("metal_square").magnets) > 0
        if scenario.faults:
            assert declared["wood_long_endPoint"] == 0
            assert isinstance(spectrometer, LyingSpectrometer)
        else:
            assert declared["wood_long_endPoint"] == len(stick.magnets)
            assert not isinstance(spectrometer, LyingSpectrometer)


def test_lie_materials_are_unusable_by_the_tool_and_unpierceable_first() -> None:
    assert lie_materials(("hit",), False)[:4] == ["plastic", "foam", "paper", "ceramic"]
    squeegee = lie_materials(("squeegee",), True)
    assert "foam" not in squeegee
    pierceable = [MATERIALS[m].pierceable for m in squeegee]
    assert pierceable == sorted(pierceable) and pierceable[0] is False and pierceable[-1] is True
    assert lie_materials(("hit", "screw"), False)[0] == "foam"  # plastic suits a screwdriver


def test_a_magnetic_pair_first_loses_its_handles_magnets_then_gets_spectrum_lies() -> None:
    catalogue = load_catalogue()
    magnetic = fault_candidates(
        Construction("metal_square", "wood_long_endPoint"), ("hit",), catalogue
    )
    assert magnetic[0] == SensorFaults(undeclared_magnets=("wood_long_endPoint",))
    assert magnetic[1] == SensorFaults(spectra={"metal_square": "plastic"})
    pierce = fault_candidates(
        Construction("yellow_foam", "screwdriver_large"), ("squeegee",), catalogue
    )
    assert all(not c.undeclared_magnets for c in pierce)
    assert pierce[0] == SensorFaults(spectra={"yellow_foam": "plastic"})


def test_scene_names_replace_the_source_suite_prefix() -> None:
    assert fault_scene_name("paper-sim", "paper-sim-hit-03") == "faults-sim-hit-03"
    assert fault_scene_name("tiny", "other-01") == "faults-sim-other-01"


def test_suite_faults_writes_trusted_rejected_scenes_bench_sim_can_list(
    tiny_suite: Path, faulted_suite: Path, fast_models: Path
) -> None:
    manifest = SuiteManifest.read(faulted_suite / "manifest.json")
    assert manifest.suite == FAULTS_SUITE and manifest.source == str(tiny_suite)
    assert [e.scenario for e in manifest.scenes] == [
        "faults-sim-hit-00",
        "faults-sim-squeegee-00",
    ]
    assert manifest.accepted == 2 and all(e.accepted for e in manifest.scenes)
    assert [e.source_scenario for e in manifest.scenes] == ["tiny-hit-00", "tiny-squeegee-00"]
    listing = list_scenes(faulted_suite, seeds=1)
    assert listing.suite == FAULTS_SUITE
    assert [s.truth for s in listing.scenes] == [
        ("metal_square", "wood_long_endPoint"),
        ("yellow_foam", "screwdriver_large"),
    ]
    components = load_components(fast_models)
    kinds = [("tiny-hit-00", "magnets"), ("tiny-squeegee-00", "spectra")]
    for scene, (source_name, kind) in zip(listing.scenes, kinds, strict=True):
        scenario = load_scenario(scene.file)
        assert scenario.name == scene.name and scenario.faults  # the case is the faulted copy
        if kind == "magnets":
            assert scenario.faults.undeclared_magnets == ("wood_long_endPoint",)
        else:
            assert set(scenario.faults.spectra) == {"yellow_foam"}
            assert scenario.faults.spectra["yellow_foam"] != "foam"
        # The world is the source's copy: same objects, poses and props.
        source = json.loads((tiny_suite / f"{source_name}.copy0.json").read_text())
        written = json.loads(scene.file.read_text())
        assert {k: v for k, v in written.items() if k not in ("name", "faults")} == {
            k: v for k, v in source.items() if k != "name"
        }
        # The verification is the source's, its copies the faulted ones, plus the faults record.
        base_name = scene.base
        check = json.loads((faulted_suite / f"{base_name}.verification.json").read_text())
        source_check = json.loads((tiny_suite / f"{source_name}.verification.json").read_text())
        assert check["copies"] == [f"{base_name}.copy0.json"]
        assert {k: v for k, v in check.items() if k not in ("faults", "copies")} == {
            k: v for k, v in source_check.items() if k != "copies"
        }
        record = check["faults"]
        assert record["source_scene"] == source_name and record["accepted"] is True
        assert record["trusted_phi"] is None and record["untrusted_phi"] > 0
        assert record["tried"][-1]["trusted_rejected"] is True
        # Re-checking the written scene agrees: trusted -inf, trust=false finite.
        assert scene.truth is not None
        again = check_faults(scenario, Construction(*scene.truth), (scene.tool,), components)
        assert again.trusted == -math.inf and again.untrusted is not None
        assert math.isfinite(again.untrusted) and again.rejected


def test_suite_faults_exits_2_on_bad_input(
    tiny_suite: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["suite", "faults", "--from", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert "--from" in capsys.readouterr().err
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    assert main(["suite", "faults", "--from", str(tiny_suite), "--out", str(a_file)]) == 2
    assert "--out" in capsys.readouterr().err
    argv = ["suite", "faults", "--from", str(tiny_suite), "--out", str(tmp_path / "o")]
    assert main([*argv, "--models", str(tmp_path / "none")]) == 2
    assert "toolsmith train --out" in capsys.readouterr().err


def test_a_candidate_that_does_not_reject_is_recorded_and_the_next_one_tried(
    tiny_suite: Path, fast_models: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from toolsmith.executive.lab import suite_faults

    def candidates(truth: Construction, tools: object, catalogue: object) -> list[SensorFaults]:
        # No fault first (the pair is not rejected); the squeegee scene gets nothing else.
        if truth.handle != "wood_long_endPoint":
            return [SensorFaults()]
        return [SensorFaults(), SensorFaults(undeclared_magnets=(truth.handle,))]

    monkeypatch.setattr(suite_faults, "fault_candidates", candidates)
    out = tmp_path / "out"
    manifest = suite_faults.build_fault_suite(tiny_suite, out, load_components(fast_models))
    hit, squeegee = manifest.scenes
    assert manifest.accepted == 1 and hit.accepted and not squeegee.accepted
    assert hit.candidates_tried == 2
    assert "no fault rejects yellow_foam on screwdriver_large (1 tried)" in str(squeegee.reason)
    tried = json.loads((out / str(hit.verification)).read_text())["faults"]["tried"]
    assert [t["trusted_rejected"] for t in tried] == [False, True]
    assert tried[0]["trusted_phi"] > 0 and tried[0]["rejected_when_trusted_only"] is False
    failed = json.loads((out / str(squeegee.verification)).read_text())["faults"]
    assert failed["accepted"] is False and (out / squeegee.file).is_file()
    assert [s.name for s in list_scenes(out, seeds=1).scenes] == ["faults-sim-hit-00-copy0"]


def test_the_executive_finds_a_faulted_pair_only_when_it_escalates(
    faulted_suite: Path, fast_models: Path, tmp_path: Path
) -> None:
    argv = ["bench", "sim", "--suite", str(faulted_suite), "--models", str(fast_models),
            "--seeds", "1"]  # fmt: skip
    assert main([*argv, "--config", "fs+h", "--out", str(tmp_path / "e.json")]) == 0
    escalated = json.loads((tmp_path / "e.json").read_text())["cases"]
    assert len(escalated) == 2
    for case in escalated:
        assert case["success"] is True and case["trusted_success"] is False
        assert case["attempts"][-1]["trust"] is False
        assert case["attempts"][-1]["outcome"] == "success"
    trusted_argv = [*argv, "--config", "fs+h", "--no-escalate", "--out", str(tmp_path / "t.json")]
    assert main(trusted_argv) == 0
    trusted = json.loads((tmp_path / "t.json").read_text())["cases"]
    assert [c["success"] for c in trusted] == [False, False]
    assert all(a["trust"] for c in trusted for a in c["attempts"])


def test_suite_faults_refuses_a_folder_holding_another_suite(
    tiny_suite: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "built"
    shutil.copytree(tiny_suite, out)  # a built suite, not its faulted copy
    before = (out / "manifest.json").read_bytes()
    argv = ["suite", "faults", "--from", str(tiny_suite), "--out", str(out)]
    assert main([*argv, "--models", str(tmp_path / "not-needed-before-this")]) == 2
    err = capsys.readouterr().err
    assert f"--out: {out} holds suite tiny, not faults-sim (from tiny)" in err
    assert (out / "manifest.json").read_bytes() == before


def test_every_pair_that_succeeded_is_faulted_in_every_copy(
    tiny_suite: Path, fast_models: Path, tmp_path: Path
) -> None:
    from toolsmith.executive.lab import suite_faults

    source = tmp_path / "two"
    shutil.copytree(tiny_suite, source)
    manifest = json.loads((source / "manifest.json").read_text())
    hit = manifest["scenes"][0]
    name = hit["scenario"]
    copy0 = json.loads((source / f"{name}.copy0.json").read_text())
    copies = [f"{name}.copy{k}.json" for k in range(3)]
    for k, copy in enumerate(copies):
        (source / copy).write_text(json.dumps({**copy0, "name": f"{name}-copy{k}"}))
    check = json.loads((source / f"{name}.verification.json").read_text())
    designated = check["pairs"][0]
    trial = designated["trials"][0]
    designated["trials"] = [{**trial, "copy": k} for k in range(3)]
    # The reverse magnetic pair worked in one copy of three: not a working pair, but a trusted
    # planner could solve that copy with it, so it is faulted too.
    failed = {**trial, "outcome": "use_failed", "use_reason": "nail_depth_mm 2 (needs 5)"}
    reverse = {
        "tool": "hit",
        "action_part": "wood_long_endPoint",
        "handle": "metal_square",
        "works": False,
        "success_rate": 0.3333,
        "trials": [{**failed, "copy": 0}, {**trial, "copy": 1}, {**failed, "copy": 2}],
    }
    check["pairs"].append(reverse)
    check.update(copies=copies, works_min=2)
    (source / f"{name}.verification.json").write_text(json.dumps(check))
    hit["copies"] = copies
    manifest["scenes"] = [hit]
    (source / "manifest.json").write_text(json.dumps(manifest))
    built = suite_faults.build_fault_suite(source, tmp_path / "out", load_components(fast_models))
    entry = built.scenes[0]
    assert entry.accepted and entry.faults is not None
    assert entry.working_pairs is not None and len(entry.working_pairs) == 1
    # The stick's magnets undeclared reject the first pair, and with them the second: a magnetic
    # join needs magnets on both (checked again in every copy, not assumed).
    assert entry.faults.undeclared_magnets == ("wood_long_endPoint",)
    assert entry.candidates_tried == 6  # two targets, three copies each
    assert "rejects all 2 pairs that succeeded while trusted in all 3 copies" in str(entry.reason)
    record = json.loads((tmp_path / "out" / str(entry.verification)).read_text())["faults"]
    assert record["targets"] == [["metal_square", "wood_long_endPoint", "hit"],
                                 ["wood_long_endPoint", "metal_square", "hit"]]  # fmt: skip
    assert [t["copy"] for t in record["tried"]] == [0, 1, 2, 0, 1, 2]
    scenario = load_scenario(tmp_path / "out" / str(entry.file))
    for part, handle in (
        ("metal_square", "wood_long_endPoint"),
        ("wood_long_endPoint", "metal_square"),
    ):
        check = check_faults(
            scenario, Construction(part, handle), ("hit",), load_components(fast_models)
        )
        assert check.rejected, (part, handle)
