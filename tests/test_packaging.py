"""The distribution: one ``toolsmith`` namespace, every subpackage listed, nothing generic."""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import toolsmith

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("planner", "perception", "manipulation", "worlds", "executive")


def _setuptools() -> dict[str, object]:
    with (ROOT / "pyproject.toml").open("rb") as handle:
        return dict(tomllib.load(handle)["tool"]["setuptools"])


def test_every_package_folder_is_installed_under_toolsmith() -> None:
    listed = set(_setuptools()["packages"])  # type: ignore[call-overload]
    found = {"toolsmith"}
    for folder in FOLDERS:
        for init in (ROOT / folder).rglob("__init__.py"):
            relative = init.parent.relative_to(ROOT).parts
            found.add(".".join(("toolsmith", *relative)))
    assert listed == found


def test_the_package_dir_maps_the_top_level_folders() -> None:
    mapping = _setuptools()["package-dir"]
    assert mapping == {"toolsmith": "toolsmith", **{f"toolsmith.{f}": f for f in FOLDERS}}


def test_the_source_tree_links_match_the_mapping() -> None:
    for folder in FOLDERS:
        link = ROOT / "toolsmith" / folder
        assert link.is_symlink() and link.resolve() == (ROOT / folder).resolve()


def test_outside_the_checkout_only_the_namespace_imports(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}

    def python(code: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True
        )

    done = python("import toolsmith, toolsmith.planner; print(toolsmith.__version__)")
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == toolsmith.__version__ != "0+unknown"
    for generic in FOLDERS:
        assert python(f"import {generic}").returncode != 0, f"'import {generic}' works"
