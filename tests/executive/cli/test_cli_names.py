"""The CLI spells out the registries' names so that it starts without importing the planner."""

from __future__ import annotations

import subprocess
import sys

from toolsmith.executive.behaviours import base
from toolsmith.executive.cli import options
from toolsmith.executive.cli.options import CONFIG_NAMES, HEURISTIC_NAMES, SEARCH_NAMES
from toolsmith.planner.benchmark import CONFIGS
from toolsmith.planner.heuristics import HEURISTICS
from toolsmith.planner.planning import SEARCHES


def test_names_match_the_registries() -> None:
    assert SEARCH_NAMES == SEARCHES
    assert tuple(HEURISTICS) == HEURISTIC_NAMES
    assert tuple(CONFIGS) == CONFIG_NAMES
    assert options.RECOVERIES == base.RECOVERIES
    assert options.PRIOR_JITTER_M == base.PRIOR_JITTER_M


def test_starting_the_cli_imports_no_planner_search_code() -> None:
    code = (
        "import sys, toolsmith.executive.cli.main as m; "
        "heavy = ('toolsmith.planner.', 'pybullet', 'torch'); "
        "print(sorted(n for n in sys.modules if n.startswith(heavy)))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
