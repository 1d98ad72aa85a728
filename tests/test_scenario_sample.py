"""The scenario suite's sample: shipped suite scenes run end to end by the executive.

A few physics-verified scenes of ``worlds/data/suites`` (one construction scene, one
adaptability scene, one failure-injection scene) run through ``toolsmith bench sim`` with the
shipped perception models, as the full sweeps do: the oracle builds a stored working pair at its
first attempt, and a faulted scene's trusted sensors never propose one. Marked
``scenario_sample``; part of ``make test`` (select it alone with ``-m scenario_sample``). The
full sweeps are benchmarks.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import pytest

from toolsmith.executive.cli.main import main
from toolsmith.executive.lab.sim_metrics import scene_of
from toolsmith.executive.lab.suite_manifest import SuiteManifest
from toolsmith.perception.model_folder import DEFAULT_MODELS_DIR
from toolsmith.worlds.scenario import DATA

pytestmark = pytest.mark.scenario_sample

SUITES = DATA / "suites"
CONSTRUCTION_SCENE = "paper-sim-hit-00"
ADAPT_SCENE = "adapt-sim-fasten-00"
FAULTS_SCENE = "faults-sim-hit-00"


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


def test_the_oracle_builds_a_stored_working_pair_from_what_it_perceives(tmp_path: Path) -> None:
    """The stored truth holds when the executive perceives, plans and builds it itself."""
    scenes = {"paper-sim": CONSTRUCTION_SCENE, "adapt-sim": ADAPT_SCENE}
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
    assert cases[ADAPT_SCENE]["task"] == "fasten"


def test_a_lying_sensor_hides_every_working_pair_while_the_sensors_are_trusted(
    tmp_path: Path,
) -> None:
    suite = _sample(tmp_path / "sample", {"faults-sim": FAULTS_SCENE})
    case = _cases(suite, tmp_path / "trusted.json", "fs+h", "--no-escalate", "--budget", "4")[
        FAULTS_SCENE
    ]
    assert not case["success"]
    assert case["attempts"] and all(a["trust"] for a in case["attempts"])
    working = _working("faults-sim", FAULTS_SCENE)
    tried = {(case["tool"], a["action_part"], a["handle"]) for a in case["attempts"]}
    assert working and not tried & working
