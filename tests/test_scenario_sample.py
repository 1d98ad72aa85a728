"""The scenario suite's sample: shipped suite scenes run end to end by the executive.

A few physics-verified scenes of ``worlds/data/suites`` (one construction scene, one
adaptability scene, one failure-injection scene) run through ``toolsmith bench sim`` with the
shipped perception models, as the full sweeps do: the oracle reproduces a stored working pair
at its first attempt, and a faulted scene's trusted sensors never propose a pair that worked.
Marked ``scenario_sample``; part of ``make test`` (select it alone with ``-m
scenario_sample``). The full sweeps are benchmarks.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import pytest

from toolsmith.executive.cli.main import main
from toolsmith.executive.lab.scene_records import read_verification
from toolsmith.executive.lab.sim_metrics import scene_of
from toolsmith.executive.lab.suite_manifest import SuiteManifest
from toolsmith.perception.model_folder import DEFAULT_MODELS_DIR
from toolsmith.worlds.foreign import missing_families
from toolsmith.worlds.scenario import DATA

SUITES = DATA / "suites"
pytestmark = [
    pytest.mark.scenario_sample,
    pytest.mark.skipif(
        bool(missing_families()),
        reason=f"foreign mesh folders absent ({', '.join(missing_families())}; ../shared/data)",
    ),
]


def first_scene(suite: str, prefix: str) -> str:
    """Return the first accepted scene of ``suite`` named ``prefix...`` whose every working
    pair succeeded in copy 0 (the copy ``--seeds 1`` runs), so the oracle's first try works."""
    folder = SUITES / suite
    manifest = SuiteManifest.read(folder / "manifest.json")
    for _, entry in manifest.accepted_scenes():
        if not entry.scenario.startswith(prefix):
            continue
        stored = read_verification(folder / str(entry.verification)).verification
        firsts = [t for p in stored.working for t in p.trials if t.copy == 0]
        if firsts and all(t.outcome == "success" for t in firsts):
            return entry.scenario
    raise AssertionError(f"{suite}: no accepted {prefix}* scene whose pairs all worked in copy 0")


def _sample(folder: Path, scenes: dict[str, str]) -> Path:
    """Write a suite folder whose manifest lists shipped scenes (suite -> scene name)."""
    folder.mkdir()
    entries = []
    for suite, name in scenes.items():
        manifest = SuiteManifest.read(SUITES / suite / "manifest.json")
        entry = next(e for e in manifest.scenes if e.scenario == name)
        assert entry.accepted, f"{suite}: {name} is not an accepted scene"

        def shipped(name: str, suite: str = suite) -> str:
            return str((SUITES / suite / name).resolve())

        copies = tuple(shipped(c) for c in entry.copies) if entry.copies else None
        verification = shipped(str(entry.verification)) if entry.verification else None
        entries.append(dataclasses.replace(entry, file=shipped(str(entry.file)), copies=copies,
                                           verification=verification))  # fmt: skip
    SuiteManifest(tuple(entries), suite="sample").write(folder / "manifest.json")
    return folder


def _cases(suite: Path, out: Path, config: str, *extra: str) -> dict[str, dict[str, Any]]:
    """Run ``bench sim`` on ``suite`` (first copy of each scene); return scene -> its case."""
    argv = ["bench", "sim", "--suite", str(suite), "--config", config, "--out", str(out)]
    code = main([*argv, "--models", str(DEFAULT_MODELS_DIR), "--seeds", "1", *extra])
    assert code == 0
    document = json.loads(out.read_text(encoding="utf-8"))
    assert document["complete"] is True
    return {scene_of(c["case"]): c for c in document["cases"]}


def _working(suite: str, name: str) -> set[tuple[str, str, str]]:
    """Return the stored working pairs (tool, action part, handle) of a shipped scene."""
    manifest = SuiteManifest.read(SUITES / suite / "manifest.json")
    entry = next(e for e in manifest.scenes if e.scenario == name)
    return {(p.tool, p.action_part, p.handle) for p in entry.working_pairs or ()}


def test_the_oracle_reproduces_a_stored_working_pair_in_copy_0(tmp_path: Path) -> None:
    """The executive, told the working pair, builds it at its first try in the copy the truth
    was measured on (the truth was found with the skills aimed at the simulator's poses)."""
    scenes = {"paper-sim": first_scene("paper-sim", "paper-sim-hit-"),
              "adapt-sim": first_scene("adapt-sim", "adapt-sim-fasten-")}  # fmt: skip
    suite = _sample(tmp_path / "sample", scenes)
    cases = _cases(suite, tmp_path / "results.json", "oracle", "--budget", "2")
    for source, name in scenes.items():
        case = cases[name]
        assert case["success"], case["reason"]
        built = [a for a in case["attempts"] if a["outcome"] == "success"]
        assert len(built) == 1 and case["failed_attempts"] == 0, case["reason"]
        assert (case["tool_built"], built[0]["action_part"], built[0]["handle"]) in _working(
            source, name
        )
    assert cases[scenes["adapt-sim"]]["task"] == "fasten"


def test_a_lying_sensor_hides_every_working_pair_while_the_sensors_are_trusted(
    tmp_path: Path,
) -> None:
    name = first_scene("faults-sim", "faults-sim-hit-")
    suite = _sample(tmp_path / "sample", {"faults-sim": name})
    case = _cases(suite, tmp_path / "trusted.json", "fs+h", "--no-escalate", "--budget", "4")[name]
    assert not case["success"]
    assert case["attempts"] and all(a["trust"] for a in case["attempts"])
    working = _working("faults-sim", name)
    tried = {(case["tool"], a["action_part"], a["handle"]) for a in case["attempts"]}
    assert working and not tried & working


def test_once_the_trusted_pairs_run_out_escalation_builds_a_tool_that_does_the_job(
    tmp_path: Path,
) -> None:
    """The same faulted scene with escalation: a construction the sensors rejected (trusted
    no more) does the job within 30 failed attempts, and no trusted one did."""
    name = first_scene("faults-sim", "faults-sim-hit-")
    suite = _sample(tmp_path / "sample", {"faults-sim": name})
    case = _cases(suite, tmp_path / "escalated.json", "fs+h", "--budget", "30")[name]
    assert case["success"], case["reason"]
    built = [a for a in case["attempts"] if a["outcome"] == "success"]
    assert len(built) == 1 and not built[0]["trust"]
    assert all(a["outcome"] != "success" for a in case["attempts"] if a["trust"])
