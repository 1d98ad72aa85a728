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
    held["props"]["pot"]["min_spheres"] = 2
    held["sources"]["manipulation/skills/join.py"] = "0" * 64  # the join's code changed
    (tmp_path / PARAMETERS_FILE).write_text(json.dumps(held), encoding="utf-8")
    with pytest.raises(ExecutiveError, match=r"sources\.manipulation/skills/join\.py was"):
        check_parameters(tmp_path, frozen_parameters())


def test_the_sources_cover_physics_and_objects_not_the_built_suites() -> None:
    sources = frozen_parameters()["sources"]
    assert "worlds/world.py" in sources and "manipulation/skills/use.py" in sources
    assert "worlds/data/foreign/objects.json" in sources and "worlds/props/pot.py" in sources
    assert not any(name.startswith("worlds/data/suites/") for name in sources)
    mappings = frozen_parameters()["constants"]["toolsmith.manipulation.skills.attachments"]
    assert mappings["PIERCE_STRENGTH_N"] == {"foam": 15.0, "paper": 20.0}


def test_the_foreign_meshes_the_versions_and_the_verification_are_frozen_too(
    tmp_path: Path,
) -> None:
    from toolsmith.worlds.foreign import missing_families

    recorded = frozen_parameters()
    assert set(recorded["environment"]) == {"pybullet", "numpy"}
    assert "executive/lab/scene_verification.py" in recorded["sources"]
    assert "executive/lab/suite_build.py" in recorded["sources"]
    if missing_families():
        pytest.skip(f"foreign mesh folders absent: {', '.join(missing_families())}")
    meshes = recorded["meshes"]
    assert "pybullet_data/duck_vhacd.urdf" in meshes
    assert any(name.startswith("ycb/") and name.endswith(".obj") for name in meshes)
    write_parameters(tmp_path, recorded)
    held = json.loads((tmp_path / PARAMETERS_FILE).read_text(encoding="utf-8"))
    held["meshes"]["pybullet_data/duck_vhacd.urdf"] = "0" * 64  # the wheel's duck changed
    (tmp_path / PARAMETERS_FILE).write_text(json.dumps(held), encoding="utf-8")
    with pytest.raises(ExecutiveError, match=r"meshes\.pybullet_data/duck_vhacd\.urdf was"):
        check_parameters(tmp_path, recorded)
    held = json.loads(json.dumps(recorded)) | {"environment": {"pybullet": "0", "numpy": "0"}}
    (tmp_path / PARAMETERS_FILE).write_text(json.dumps(held), encoding="utf-8")
    with pytest.raises(ExecutiveError, match=r"environment\.numpy was '?0'?, is"):
        check_parameters(tmp_path, recorded)


def test_bench_is_told_each_section_in_which_a_suites_parameters_differ(tmp_path: Path) -> None:
    from toolsmith.executive.lab.frozen_parameters import parameter_differences

    now = frozen_parameters()
    assert parameter_differences(tmp_path, now) is None  # nothing recorded
    write_parameters(tmp_path, now)
    assert parameter_differences(tmp_path, now) == []
    held = json.loads((tmp_path / PARAMETERS_FILE).read_text(encoding="utf-8"))
    held["props"]["pot"]["min_spheres"] = 3
    del held["meshes"]
    (tmp_path / PARAMETERS_FILE).write_text(json.dumps(held), encoding="utf-8")
    differences = parameter_differences(tmp_path, now)
    assert differences is not None and len(differences) == 2
    assert "props.pot.min_spheres was 3, is 2" in differences[0]
    assert differences[1] == "meshes not recorded in the folder"
