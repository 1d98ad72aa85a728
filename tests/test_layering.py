"""The package layering of STYLE.md ("Allowed imports"), checked on every import with ``ast``."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("planner", "perception", "manipulation", "worlds", "executive")
PROJECT = {*PACKAGES, "tests"}

ALLOWED = {
    "executive": {"planner", "perception", "manipulation", "worlds"},
    "perception": {"worlds"},
    "manipulation": {"worlds"},
    "planner": set(),
    "worlds": set(),
}
"""Package -> the other project packages it may import."""

PLANNER_THIRD_PARTY = {"pddl", "lark", "numpy"}


def imported_modules(source: str, filename: str = "<source>") -> list[tuple[int, str]]:
    """Return ``(line, absolute module name)`` of every import in ``source``.

    Relative imports stay inside their package and are left out.
    """
    found = []
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, ast.Import):
            found.extend((node.lineno, alias.name) for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.append((node.lineno, node.module))
    return found


def violations(package: str, source: str, filename: str = "<source>") -> list[str]:
    """Return a message for every import in ``source`` that ``package`` may not make."""
    problems = []
    for line, module in imported_modules(source, filename):
        top = module.split(".")[0]
        where = f"{filename}:{line}: {package} imports {module}"
        if top in PROJECT and top != package and top not in ALLOWED[package]:
            problems.append(f"{where} (allowed: {', '.join(sorted(ALLOWED[package])) or 'none'})")
        if top == "py_trees" and package != "executive":
            problems.append(f"{where} (only executive imports py_trees)")
        third_party = top not in PROJECT and top not in sys.stdlib_module_names
        if package == "planner" and third_party and top not in PLANNER_THIRD_PARTY:
            problems.append(f"{where} (planner may import only pddl, lark, numpy, stdlib)")
    return problems


def project_files() -> list[tuple[str, Path]]:
    return [
        (package, path)
        for package in PACKAGES
        for path in sorted((ROOT / package).rglob("*.py"))
        if "__pycache__" not in path.parts
    ]


def test_the_walk_finds_the_packages() -> None:
    files = {path.relative_to(ROOT).as_posix() for _, path in project_files()}
    assert "planner/parsing.py" in files
    assert "executive/__main__.py" in files
    assert {p for p, _ in project_files()} == set(PACKAGES)


@pytest.mark.parametrize("package", PACKAGES)
def test_no_forbidden_import(package: str) -> None:
    problems = []
    for owner, path in project_files():
        if owner == package:
            source = path.read_text(encoding="utf-8")
            problems += violations(package, source, path.relative_to(ROOT).as_posix())
    assert problems == []


@pytest.mark.parametrize(
    ("package", "source", "expected"),
    [
        ("planner", "from executive.commands import run_command", 1),
        ("planner", "import perception.point_cloud", 1),
        ("planner", "import scipy.optimize", 1),
        ("planner", "import py_trees", 2),
        ("planner", "import numpy as np\nimport lark\nfrom pddl.parser import x", 0),
        ("planner", "from __future__ import annotations\nimport json, heapq", 0),
        ("planner", "from . import task\nfrom .search import space", 0),
        ("planner", "def f():\n    import tests.conftest\n", 1),
        ("worlds", "from planner.task import Task", 1),
        ("perception", "from worlds.pose import Pose\nimport torch", 0),
        ("perception", "from manipulation import grasp", 1),
        ("manipulation", "import perception", 1),
        ("manipulation", "import py_trees.behaviour", 1),
        ("executive", "import planner, perception, manipulation, worlds, py_trees", 0),
        ("executive", "from tests.conftest import SHARED_DATA", 1),
    ],
)
def test_the_checker_itself(package: str, source: str, expected: int) -> None:
    assert len(violations(package, source)) == expected
