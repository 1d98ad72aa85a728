"""``toolsmith bench sim --jobs 2`` as a real process: killed or stopped, it leaves no worker.

SIGKILL of the command leaves none of its workers (nor multiprocessing's resource tracker)
running; SIGTERM stops it with exit 143, the results file holding the cases finished so far
with ``complete: false``.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from process_tree import GONE_WITHIN_S, descendants, kill_all, wait_gone
from test_bench_sim import _tiny_suite

pytestmark = [
    pytest.mark.slow,  # a case of the tiny suite takes about 10 s of physics
    pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc"),
]

STARTS_WITHIN_S = 120.0
"""How long the command may take to start its workers or finish its first case."""


@pytest.fixture(scope="module")
def tiny_suite(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _tiny_suite(tmp_path_factory.mktemp("suite") / "tiny")


def _start(suite: Path, models: Path, out: Path) -> subprocess.Popen[str]:
    """Start ``toolsmith bench sim --jobs 2`` over four cases, in its own session."""
    argv = [sys.executable, "-m", "toolsmith", "bench", "sim", "--suite", str(suite),
            "--models", str(models), "--out", str(out), "--config", "fs+h,ucs",
            "--jobs", "2"]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    return subprocess.Popen(
        argv,
        env=env,
        text=True,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )


def _wait_for(what: str, ready: object, process: subprocess.Popen[str]) -> None:
    """Poll ``ready()`` until true; fail naming ``what`` when the command ends or time runs out."""
    assert callable(ready)
    deadline = time.monotonic() + STARTS_WITHIN_S
    while not ready():
        if process.poll() is not None or time.monotonic() > deadline:
            process.kill()
            _, err = process.communicate(timeout=60)
            pytest.fail(f"no {what} (exit {process.returncode}): {err[-2000:]}")
        time.sleep(0.2)


def test_sigkill_of_bench_sim_leaves_no_worker(
    tiny_suite: Path, fast_models: Path, tmp_path: Path
) -> None:
    process = _start(tiny_suite, fast_models, tmp_path / "sim.json")
    helpers: set[int] = set()

    def workers_up() -> bool:
        helpers.update(descendants(process.pid))
        return len(helpers) >= 3  # two workers and the resource tracker

    _wait_for("workers", workers_up, process)
    os.kill(process.pid, signal.SIGKILL)
    process.wait(timeout=60)  # not communicate(): a worker left behind holds stderr open
    left = wait_gone(helpers, GONE_WITHIN_S)
    kill_all(left)
    process.communicate(timeout=60)
    assert not left, f"left running after SIGKILL of bench sim: {sorted(left)}"


def test_sigterm_of_bench_sim_exits_143_keeping_the_finished_cases(
    tiny_suite: Path, fast_models: Path, tmp_path: Path
) -> None:
    out = tmp_path / "sim.json"
    process = _start(tiny_suite, fast_models, out)
    helpers: set[int] = set()

    def first_case_saved() -> bool:
        helpers.update(descendants(process.pid))
        return out.is_file()

    _wait_for("saved case", first_case_saved, process)
    os.kill(process.pid, signal.SIGTERM)
    _, err = process.communicate(timeout=60)
    left = wait_gone(helpers, GONE_WITHIN_S)
    kill_all(left)
    assert process.returncode == 143, err
    assert "toolsmith: stopped by SIGTERM" in err and "Traceback" not in err, err
    assert not left, f"workers left running after SIGTERM: {sorted(left)}"
    data = json.loads(out.read_text())
    assert data["complete"] is False
    assert 1 <= len(data["cases"]) < 4
    assert {c["config"] for c in data["cases"]} <= {"fs+h", "ucs"}
    assert not list(tmp_path.glob("*.tmp"))  # no half-written file left beside it
