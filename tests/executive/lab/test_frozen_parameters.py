"""Tests of the parameters a suite build freezes before it starts."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.frozen_parameters import (
    PARAMETERS_FILE,
    check_parameters,
    frozen_parameters,
    write_parameters,
)


def test_the_thresholds_and_skill_constants_are_recorded() -> None:
    recorded = frozen_parameters()
    assert recorded["props"]["pot"]["min_spheres"] == 2
    assert "toolsmith.manipulation.skills.join" in recorded["constants"]
    suites = recorded["constants"]["toolsmith.worlds.suites"]
    assert suites["COPIES"] == 3 and suites["FOREIGN_PER_SCENE"] == 3
    assert recorded["constants"]["toolsmith.executive.lab.scene_verification"]["WORKS_MIN"] == 2
    assert recorded["code"]["version"]


def test_a_build_resumes_only_with_the_parameters_it_started_with(tmp_path: Path) -> None:
    check_parameters(tmp_path, frozen_parameters())  # no file yet: nothing to compare
    write_parameters(tmp_path, frozen_parameters())
    check_parameters(tmp_path, frozen_parameters())
    held = json.loads((tmp_path / PARAMETERS_FILE).read_text(encoding="utf-8"))
    held["code"]["commit"] = "another"  # another commit alone changes no number
    held["props"]["pot"]["min_spheres"] = 3
    (tmp_path / PARAMETERS_FILE).write_text(json.dumps(held), encoding="utf-8")
    with pytest.raises(ExecutiveError, match=r"props\.pot\.min_spheres was 3, is 2"):
        check_parameters(tmp_path, frozen_parameters())
