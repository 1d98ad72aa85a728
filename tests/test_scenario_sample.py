"""The scenario suite's sample: shipped suite scenes run end to end by the executive.

A few physics-verified scenes of ``worlds/data/suites`` (one construction scene, one
adaptability scene, one failure-injection scene) run through ``toolsmith bench sim`` with the
shipped perception models, as the full sweeps do. Marked ``scenario_sample``; part of
``make test`` (select it alone with ``-m scenario_sample``). The full sweeps are benchmarks.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import pytest

from toolsmith.executive.cli.main import main
from toolsmith.executive.lab.suite_manifest import SuiteManifest
from toolsmith.perception.model_folder import DEFAULT_MODELS_DIR
from toolsmith.worlds.scenario import DATA

pytestmark = pytest.mark.scenario_sample

SUITES = DATA / "suites"


def _sample(folder: Path, scenes: dict[str, str]) -> Path:
    """Write a suite folder whose manifest lists shipped scenes (suite -> scene name)."""
    folder.mkdir()
    entries = []
    for suite, name in scenes.items():
        manifest = SuiteManifest.read(SUITES / suite / "manifest.json")
        entry = next(e for e in manifest.scenes if e.scenario == name)
        assert entry.accepted, f"{suite}: {name} is not an accepted scene"
        file = str((SUITES / suite / str(entry.file)).resolve())
        entries.append(dataclasses.replace(entry, file=file))
    SuiteManifest(tuple(entries), suite="sample").write(folder / "manifest.json")
    return folder


def _cases(suite: Path, out: Path, *extra: str) -> dict[str, dict[str, Any]]:
    argv = ["bench", "sim", "--suite", str(suite), "--config", "fs+h", "--out", str(out)]
    code = main([*argv, "--models", str(DEFAULT_MODELS_DIR), "--budget", "10", *extra])
    assert code == 0
    document = json.loads(out.read_text(encoding="utf-8"))
    assert document["complete"] is True
    return {c["case"]: c for c in document["cases"]}


def test_a_construction_and_an_adaptability_scene_build_the_right_tool(tmp_path: Path) -> None:
    suite = _sample(
        tmp_path / "sample",
        {"paper-sim": "paper-sim-hit-00", "adapt-sim": "adapt-sim-fasten-00"},
    )
    cases = _cases(suite, tmp_path / "results.json")
    hit, fasten = cases["paper-sim-hit-00"], cases["adapt-sim-fasten-00"]
    for case in (hit, fasten):
        assert case["success"], case["reason"]
        assert case["tool_built"] == case["tool"]
        built = [a for a in case["attempts"] if a["outcome"] == "success"]
        assert [(a["action_part"], a["handle"]) for a in built] == [tuple(case["truth"])]
    assert fasten["task"] == "fasten" and fasten["tool"] == "screw"


def test_a_lying_sensor_is_found_only_by_escalating(tmp_path: Path) -> None:
    suite = _sample(tmp_path / "sample", {"faults-sim": "faults-sim-hit-00"})
    escalated = _cases(suite, tmp_path / "escalated.json")["faults-sim-hit-00"]
    assert escalated["success"] and not escalated["trusted_success"]
    assert escalated["attempts"][-1]["trust"] is False
    trusted = _cases(suite, tmp_path / "trusted.json", "--no-escalate")["faults-sim-hit-00"]
    assert not trusted["success"]
    assert all(a["trust"] for a in trusted["attempts"])
