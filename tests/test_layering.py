"""The package layering of STYLE.md ("Allowed imports"), checked on every import with ``ast``.

Every project import is spelled ``toolsmith.<package>...``; a bare ``planner`` or ``executive``
is the old layout and fails. The layers, top down: ``benchmarks`` -> ``executive.cli`` ->
``executive.lab`` -> ``executive`` -> ``planner``, ``perception``, ``manipulation`` -> ``worlds``
(``perception`` and ``manipulation`` never import each other; ``planner`` and ``worlds`` import
no other project package). The module graph, deferred imports included, has no cycle.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("planner", "perception", "manipulation", "worlds", "executive")
UNITS = (*PACKAGES, "executive.lab", "executive.cli", "benchmarks", "toolsmith")
"""The layering units: the five packages, the executive's two rooms, the benchmarks and the
namespace's own modules (``toolsmith/__init__.py`` and ``__main__.py``)."""

_BELOW_EXECUTIVE = {"planner", "perception", "manipulation", "worlds"}
ALLOWED: dict[str, set[str]] = {
    "worlds": set(),
    "planner": set(),
    "perception": {"worlds"},
    "manipulation": {"worlds"},
    "executive": _BELOW_EXECUTIVE,
    "executive.lab": {"executive", *_BELOW_EXECUTIVE},
    "executive.cli": {"toolsmith", "executive.lab", "executive", *_BELOW_EXECUTIVE},
    "benchmarks": {"executive.cli", "executive.lab", "executive", *_BELOW_EXECUTIVE},
    "toolsmith": {"executive.cli"},
}
"""Unit -> the other units it may import (``toolsmith`` is the root package: its version)."""

PLANNER_THIRD_PARTY = {"pddl", "lark", "numpy"}
"""The planner's third-party imports: the ``pddl`` library, its parser library Lark (compiled
once and cached on disk by :mod:`toolsmith.planner.pddl.parsing`) and numpy."""
OLD_TOPS = {*PACKAGES, "tests"}


def unit_of(module: str) -> str | None:
    """Return the layering unit of a dotted module name, or None outside the project."""
    if module == "benchmarks" or module.startswith("benchmarks."):
        return "benchmarks"
    if module == "toolsmith":
        return "toolsmith"
    if not module.startswith("toolsmith."):
        return None
    rest = module.removeprefix("toolsmith.")
    for room in ("executive.cli", "executive.lab"):
        if rest == room or rest.startswith(room + "."):
            return room
    top = rest.split(".")[0]
    return top if top in PACKAGES else "toolsmith"


def module_name(path: Path) -> str:
    """Return the dotted name a project file is imported as (``toolsmith.`` for the packages)."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    name = ".".join(parts)
    return name if parts[0] in ("benchmarks", "toolsmith") else "toolsmith." + name


def imported_modules(
    source: str, filename: str = "<source>", module: str = "m"
) -> list[tuple[int, str, tuple[str, ...]]]:
    """Return ``(line, absolute module, imported names)`` of every import in ``source``.

    Relative imports are resolved against ``module`` (the importing module's dotted name; a
    package's own name for its ``__init__``). Imports inside functions count as well.
    """
    found: list[tuple[int, str, tuple[str, ...]]] = []
    is_package = filename.endswith("__init__.py")
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, ast.Import):
            found.extend((node.lineno, alias.name, ()) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            names = tuple(alias.name for alias in node.names)
            if node.level == 0 and node.module:
                found.append((node.lineno, node.module, names))
            elif node.level:
                base = module.split(".")
                base = base if is_package else base[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join([*base, *([node.module] if node.module else [])])
                found.append((node.lineno, target, names))
    return found


def violations(unit: str, source: str, filename: str = "<source>", module: str = "m") -> list[str]:
    """Return a message for every import in ``source`` that ``unit`` may not make."""
    problems = []
    for line, imported, _ in imported_modules(source, filename, module):
        top = imported.split(".")[0]
        where = f"{filename}:{line}: {unit} imports {imported}"
        if top in OLD_TOPS:
            problems.append(f"{where} (project imports are spelled toolsmith.<package>; no tests)")
            continue
        target = unit_of(imported)
        if target is not None and target != unit and target not in ALLOWED[unit]:
            allowed = ", ".join(sorted(ALLOWED[unit])) or "none"
            problems.append(f"{where} (allowed: {allowed})")
        if top == "py_trees" and not unit.startswith("executive"):
            problems.append(f"{where} (only executive imports py_trees)")
        third_party = target is None and top not in sys.stdlib_module_names
        if unit == "planner" and third_party and top not in PLANNER_THIRD_PARTY:
            problems.append(f"{where} (planner may import only pddl, lark, numpy, stdlib)")
    return problems


def project_files() -> list[tuple[str, Path]]:
    """Return ``(unit, path)`` of every Python file of the packages and the benchmarks."""
    files = [(unit_of(module_name(p)) or "", p) for p in sorted((ROOT / "toolsmith").glob("*.py"))]
    for folder in (*PACKAGES, "benchmarks"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            if "__pycache__" not in path.parts:
                unit = unit_of(module_name(path))
                assert unit is not None
                files.append((unit, path))
    return files


def import_graph() -> dict[str, set[str]]:
    """Return module -> the project modules it imports (a package's name means its __init__)."""
    sources = {module_name(path): path for _, path in project_files()}
    graph: dict[str, set[str]] = {name: set() for name in sources}
    for name, path in sources.items():
        text = path.read_text(encoding="utf-8")
        for _, imported, names in imported_modules(text, str(path), name):
            for leaf in names or ("",):
                submodule = f"{imported}.{leaf}"
                target = submodule if leaf and submodule in sources else imported
                if target in sources and target != name:
                    graph[name].add(target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Return the strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in sorted(graph.get(node, ())):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_the_walk_finds_the_units() -> None:
    files = {path.relative_to(ROOT).as_posix() for _, path in project_files()}
    assert "planner/pddl/parsing.py" in files
    assert "executive/cli/main.py" in files
    assert "benchmarks/planner_speed.py" in files
    assert {unit for unit, _ in project_files()} == set(UNITS)


@pytest.mark.parametrize("unit", UNITS)
def test_no_forbidden_import(unit: str) -> None:
    problems = []
    for owner, path in project_files():
        if owner == unit:
            source = path.read_text(encoding="utf-8")
            where = path.relative_to(ROOT).as_posix()
            problems += violations(unit, source, where, module_name(path))
    assert problems == []


def test_no_import_cycle() -> None:
    assert cycles(import_graph()) == []


def test_the_cycle_finder_itself() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert cycles(graph) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_relative_imports_are_resolved() -> None:
    source = "from . import task\nfrom ..worlds import pose\nfrom .search.space import X\n"
    found = imported_modules(source, "planner/x.py", "toolsmith.planner.x")
    assert [m for _, m, _ in found] == [
        "toolsmith.planner",
        "toolsmith.worlds",
        "toolsmith.planner.search.space",
    ]


@pytest.mark.parametrize(
    ("unit", "source", "expected"),
    [
        ("planner", "from toolsmith.executive.cli.plan import run_command", 1),
        ("planner", "import toolsmith.perception.point_cloud", 1),
        ("planner", "import scipy.optimize", 1),
        ("planner", "import py_trees", 2),
        ("planner", "import numpy as np\nimport lark\nfrom pddl.parser import x", 0),
        ("planner", "from __future__ import annotations\nimport json, heapq", 0),
        ("planner", "from toolsmith.planner.search import space", 0),
        ("planner", "def f():\n    import tests.conftest\n", 1),
        ("planner", "from planner.task import Task", 1),
        ("worlds", "from toolsmith.planner.task import Task", 1),
        ("perception", "from toolsmith.worlds.pose import Pose\nimport torch", 0),
        ("perception", "from toolsmith.manipulation import grasp", 1),
        ("manipulation", "import toolsmith.perception", 1),
        ("manipulation", "import py_trees.behaviour", 1),
        ("executive", "import toolsmith.planner, toolsmith.worlds, py_trees", 0),
        ("executive", "from toolsmith.executive.lab.report import x", 1),
        ("executive", "from toolsmith.executive.cli.main import main", 1),
        ("executive.lab", "from toolsmith.executive.runner import run_scenario", 0),
        ("executive.lab", "from toolsmith.executive.cli.run import run_command", 1),
        ("executive.cli", "from toolsmith.executive.lab.report import x\nimport toolsmith", 0),
        ("executive", "from tests.conftest import SHARED_DATA", 1),
        ("benchmarks", "from toolsmith.executive.lab.bench_sim import x", 0),
        ("benchmarks", "from tests.conftest import SHARED_DATA", 1),
        ("toolsmith", "from toolsmith.executive.cli.main import main", 0),
        ("toolsmith", "from toolsmith.executive.runner import run_scenario", 1),
    ],
)
def test_the_checker_itself(unit: str, source: str, expected: int) -> None:
    assert len(violations(unit, source)) == expected
