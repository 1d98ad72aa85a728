"""The shipped suites' stored verdicts agree with the task props as they are now.

A suite's ground truth is what physics measured when it was verified; the verdict on each
measurement is the prop's threshold. When a threshold changes, the suites must be verified
again (``toolsmith suite verify``); these tests fail until they are.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from toolsmith.executive.lab.suite_manifest import SuiteManifest
from toolsmith.manipulation.skills.use import TASK_PROPS
from toolsmith.worlds.props import PotParams
from toolsmith.worlds.scenario import DATA, load_scenario
from toolsmith.worlds.world import World

SUITES = DATA / "suites"
SUITE_NAMES = ("paper-sim", "adapt-sim", "faults-sim")


def _scenes(suite: str) -> list[tuple[Path, dict[str, Any]]]:
    """Return (scenario file, verification document) of every accepted scene of ``suite``."""
    folder = SUITES / suite
    manifest = SuiteManifest.read(folder / "manifest.json")
    scenes = []
    for _, entry in manifest.accepted_scenes():
        document = json.loads((folder / str(entry.verification)).read_text(encoding="utf-8"))
        scenes.append((folder / str(entry.file), document))
    return scenes


def _used_pairs(document: dict[str, Any]) -> Iterator[dict[str, Any]]:
    """Yield every stored pair (and the settled-world run) whose use was measured."""
    pairs = [*document["pairs"], *([document["settled"]] if document.get("settled") else [])]
    for pair in pairs:
        if pair["outcome"] != "attach_failed" and pair.get("use_reason"):
            yield pair


def _use_measured(pair: dict[str, Any]) -> dict[str, float]:
    """Return a stored pair's use measurements under the prop's own names."""
    return {k.removeprefix("use."): v for k, v in pair["measured"].items() if k.startswith("use.")}


@pytest.mark.parametrize("suite", SUITE_NAMES)
def test_every_stored_use_verdict_is_the_props_verdict_now(suite: str) -> None:
    scenes = _scenes(suite)
    checked = 0
    for scenario_file, document in scenes:
        with World.create(load_scenario(scenario_file)) as world:
            props = {prop.kind: prop for prop in world.props}
            for pair in _used_pairs(document):
                verdict = props[TASK_PROPS[pair["tool"]]].judge(_use_measured(pair))
                where = f"{scenario_file.name}: {pair['action_part']} on {pair['handle']}"
                assert f"(needs {verdict.threshold})" in pair["use_reason"], where
                assert verdict.success is (pair["outcome"] == "success"), where
                checked += 1
    assert checked > len(scenes)


def test_the_pots_threshold_lies_between_working_and_failing_ladles() -> None:
    """Every designated ladle lands more spheres than needed, every other scoop use fewer."""
    needed = PotParams().min_spheres
    designated, others = [], []
    for suite in ("paper-sim", "adapt-sim"):
        for _, document in _scenes(suite):
            for pair in _used_pairs(document):
                if pair["tool"] == "scoop":
                    count = _use_measured(pair)["spheres_in_bowl"]
                    (designated if pair.get("designated") else others).append(count)
    assert len(designated) >= 20 and others
    assert min(designated) > needed > max(others)
