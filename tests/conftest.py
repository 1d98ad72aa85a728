"""Shared test configuration: the ``--slow`` option and the recorded data in ``../shared/data``."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]

# pytest puts tests/ on sys.path for this conftest, and the editable install finds the project
# through a meta-path finder that runs after the path finder, so tests/planner and
# tests/executive (folders without __init__.py) would shadow the real packages as namespace
# packages. A regular package on sys.path wins over namespace portions.
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))
SHARED_DATA = (REPO_ROOT / ".." / "shared" / "data").resolve()

REAL_TASKS = {
    "hit": "assembly",
    "screw": "assembly",
    "flip": "cooking",
    "scoop": "cooking",
    "rake": "cleaning",
    "squeegee": "cleaning",
}
"""Tool -> domain folder of the paper's six tasks under ``robogyver/pddl``."""


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--slow", action="store_true", default=False, help="run tests marked slow")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--slow"):
        return
    skip = pytest.mark.skip(reason="slow test: run with --slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The recorded data folder ``../shared/data``; skips the test when it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip("../shared/data is absent")
    return SHARED_DATA


@pytest.fixture(scope="session")
def real_task_files(shared_data: Path) -> dict[str, tuple[Path, Path]]:
    """Tool -> (domain file, problem file) of the paper's six tasks."""
    root = shared_data / "robogyver" / "pddl"
    return {
        tool: (root / domain / "domain.pddl", root / domain / tool / "task01.pddl")
        for tool, domain in REAL_TASKS.items()
    }


@pytest.fixture(scope="session")
def real_scores(shared_data: Path) -> Path:
    """The authors' score-table folder."""
    return shared_data / "robogyver" / "scores"
