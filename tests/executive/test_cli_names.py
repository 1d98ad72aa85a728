"""The CLI spells out the registries' names so that it starts without importing the planner."""

from __future__ import annotations

import subprocess
import sys

from executive.__main__ import CONFIG_NAMES, HEURISTIC_NAMES, SEARCH_NAMES
from planner.benchmark import CONFIGS
from planner.heuristics import HEURISTICS
from planner.planning import SEARCHES


def test_names_match_the_registries() -> None:
    assert SEARCH_NAMES == SEARCHES
    assert tuple(HEURISTICS) == HEURISTIC_NAMES
    assert tuple(CONFIGS) == CONFIG_NAMES


def test_starting_the_cli_imports_no_planner_search_code() -> None:
    code = (
        "import sys, executive.__main__ as m; "
        "print(sorted(n for n in sys.modules if n.startswith(('planner.', 'pybullet', 'torch'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
