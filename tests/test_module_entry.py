"""``python -m toolsmith`` exits with the command's own code after a stop signal."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# A KeyboardInterrupt that ends code run from a string (as a signal can, during an import that
# creates a dataclass), caught by the program, which then exits 143 as a SIGTERM'd command does.
PROGRAM = """
try:
    exec("raise KeyboardInterrupt")
except KeyboardInterrupt:
    pass
{exit}
"""


def _run_module(tmp_path: Path, exit_line: str) -> int:
    package = tmp_path / "stopped"
    package.mkdir()
    (package / "__main__.py").write_text(PROGRAM.format(exit=exit_line), encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(ROOT)])}
    return subprocess.run([sys.executable, "-m", "stopped"], env=env, timeout=60).returncode


def test_cpython_under_dash_m_would_end_by_sigint(tmp_path: Path) -> None:
    # Why toolsmith/__main__.py has exit_after_stop: without it, the caught interrupt still
    # ends the process by SIGINT (-2), so a SIGTERM'd command would read as 130, not 143.
    assert _run_module(tmp_path, "raise SystemExit(143)") == -2


@pytest.mark.parametrize("code", [129, 130, 143])
def test_exit_after_stop_keeps_the_commands_code(tmp_path: Path, code: int) -> None:
    line = f"from toolsmith.__main__ import exit_after_stop\nexit_after_stop({code})"
    assert _run_module(tmp_path, line) == code
