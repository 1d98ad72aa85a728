"""Shared test configuration: the ``--slow`` option and the recorded data in ``../shared/data``."""

from __future__ import annotations

from pathlib import Path

import pytest

from toolsmith.worlds.numerics import pin_blas_kernels

# Before any test module imports numpy: the same BLAS kernels as `toolsmith` (see worlds.numerics).
pin_blas_kernels()

from toolsmith.planner.benchmark import task_files  # noqa: E402  (after the BLAS pinning)

REPO_ROOT = Path(__file__).resolve().parents[1]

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
    return {tool: task_files(root, domain, tool) for tool, domain in REAL_TASKS.items()}


@pytest.fixture(scope="session")
def real_scores(shared_data: Path) -> Path:
    """The authors' score-table folder."""
    return shared_data / "robogyver" / "scores"


@pytest.fixture(scope="session")
def fast_models(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder of small perception models, trained once per session (``fast`` config)."""
    from toolsmith.perception.training import train_perception

    folder = tmp_path_factory.mktemp("fast_models")
    train_perception(folder, "fast", seed=0)
    return folder
