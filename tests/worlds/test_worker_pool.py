"""Tests of ``worlds.worker_pool``: workers that never outlive their parent, real processes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from process_tree import GONE_WITHIN_S, descendants, kill_all, wait_gone

from toolsmith.worlds.worker_pool import EXIT_ORPHANED

LINUX = sys.platform.startswith("linux")

# A process that forks a child, lets it arm ``ARM`` (a statement using ``worker_pool``), prints
# the child's pid and exits at once, leaving the child an orphan that would sleep for a minute.
ORPHAN_SCRIPT = """
import os, sys, time
from toolsmith.worlds import worker_pool
ready_r, ready_w = os.pipe()
parent = os.getpid()
child = os.fork()
if child == 0:
    devnull = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):
        os.dup2(devnull, fd)
    {arm}
    os.write(ready_w, b"x")
    time.sleep(60)
    os._exit(0)
os.read(ready_r, 1)
print(child, flush=True)
os._exit(0)
"""

# A process with a pool of two spawned workers busy for a minute each; it prints READY once
# both exist, and answers Ctrl-C by printing INTERRUPTED and exiting 130.
POOL_SCRIPT = """
import multiprocessing, signal, sys, time
from concurrent.futures import as_completed
from toolsmith.worlds.worker_pool import GROUP_SIGNALS, worker_pool
if __name__ == "__main__":
    # A child inherits its starter's ignored or blocked signals: the test runner's state (in
    # two full runs a Ctrl-C never reached this process) must not decide what is tested here.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, GROUP_SIGNALS)
    try:
        with worker_pool(2, multiprocessing.get_context("spawn")) as pool:
            futures = [pool.submit(time.sleep, 60) for _ in range(4)]
            print("READY", flush=True)
            for future in as_completed(futures):
                future.result()
    except KeyboardInterrupt:
        print("INTERRUPTED", flush=True)
        sys.exit(130)
"""


def _python(script: str, **kwargs: object) -> subprocess.Popen[str]:
    """Start ``script`` in a new session (its own process group), with the project importable."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    return subprocess.Popen(  # type: ignore[call-overload]
        [sys.executable, "-c", script],
        env=env,
        text=True,
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        **kwargs,
    )


def _orphan(arm: str) -> int:
    """Run :data:`ORPHAN_SCRIPT` with ``arm``; return the orphan's pid once its parent exited."""
    script = ORPHAN_SCRIPT.format(arm=arm)
    done = subprocess.run(
        [sys.executable, "-c", script],
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    return int(done.stdout)


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_the_parent_watch_ends_an_orphan_when_its_parent_pid_changes() -> None:
    orphan = _orphan("worker_pool.start_parent_watch(parent, 0.1)")
    left = wait_gone({orphan})
    kill_all(left)
    assert not left, "the orphan kept running after its parent exited"


@pytest.mark.skipif(not LINUX, reason="prctl(PR_SET_PDEATHSIG) is Linux's")
def test_the_parent_death_signal_kills_an_orphan() -> None:
    orphan = _orphan("assert worker_pool.die_with_parent()")
    left = wait_gone({orphan})
    kill_all(left)
    assert not left, "the kernel did not kill the orphan when its parent exited"


def test_a_worker_whose_parent_is_already_gone_exits_at_once() -> None:
    # The expected parent is not this process's parent: the initializer's race check fires.
    script = "import os, time\nfrom toolsmith.worlds.worker_pool import watch_parent\n"
    script += "watch_parent(os.getppid() + 1 if os.getppid() != 1 else 2)\ntime.sleep(60)\n"
    process = _python(script)
    _, err = process.communicate(timeout=60)
    assert process.returncode == EXIT_ORPHANED, err


def test_a_worker_ignores_the_signals_sent_to_its_group() -> None:
    script = textwrap.dedent(
        """
        import os, time
        from toolsmith.worlds.worker_pool import watch_parent
        watch_parent(os.getppid())
        print("ready", flush=True)
        time.sleep(1.0)
        print("done", flush=True)
        """
    )
    process = _python(script)
    assert process.stdout is not None
    assert process.stdout.readline().strip() == "ready"
    for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        os.killpg(process.pid, signum)
    out, err = process.communicate(timeout=60)
    assert (process.returncode, out.strip()) == (0, "done"), err


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_sigkill_of_the_parent_leaves_no_worker() -> None:
    process = _python(POOL_SCRIPT)
    assert process.stdout is not None
    assert process.stdout.readline().strip() == "READY"
    deadline = time.monotonic() + GONE_WITHIN_S
    helpers = descendants(process.pid)
    while len(helpers) < 3 and time.monotonic() < deadline:  # two workers, the resource tracker
        time.sleep(0.1)
        helpers = descendants(process.pid)
    assert len(helpers) >= 2, helpers
    os.kill(process.pid, signal.SIGKILL)
    process.wait(timeout=60)  # not communicate(): a worker left behind holds the pipes open
    left = wait_gone(helpers)
    kill_all(left)
    process.communicate(timeout=60)
    assert not left, f"left running after the parent's SIGKILL: {sorted(left)}"


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_ctrl_c_to_the_group_cancels_the_queue_and_ends_the_workers() -> None:
    process = _python(POOL_SCRIPT)
    assert process.stdout is not None
    assert process.stdout.readline().strip() == "READY"
    deadline = time.monotonic() + GONE_WITHIN_S
    workers = descendants(process.pid)
    while len(workers) < 2 and time.monotonic() < deadline:
        time.sleep(0.1)
        workers = descendants(process.pid)
    os.killpg(process.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
    # Without the pool's stop the parent would wait for four one-minute cases.
    out, err = process.communicate(timeout=45)
    left = wait_gone(workers)
    kill_all(left)
    assert process.returncode == 130 and out.split() == ["INTERRUPTED"], err
    assert "Traceback" not in err  # no worker saw the Ctrl-C
    assert not left, f"workers left running: {sorted(left)}"


def test_a_ctrl_c_while_the_workers_start_reaches_none_of_them() -> None:
    """Workers start with the group signals blocked until they ignore them: a Ctrl-C sent while
    they import (before their initializer ran) used to kill them in their bootstrap, with a
    traceback each."""
    for _ in range(3):
        process = _python(POOL_SCRIPT)
        assert process.stdout is not None
        assert process.stdout.readline().strip() == "READY"
        time.sleep(0.05)  # the workers are still starting
        os.killpg(process.pid, signal.SIGINT)
        out, err = process.communicate(timeout=45)
        assert process.returncode == 130 and out.split() == ["INTERRUPTED"], err
        assert "KeyboardInterrupt" not in err and "Traceback" not in err, err


# A parent that starts one spawned child (which makes the folder argv[2]) and dies the moment the
# child exists, before multiprocessing's own spawn would have written the child's bootstrap.
DIES_AT_SPAWN_SCRIPT = """
import multiprocessing, os, sys
import multiprocessing.util as util
from multiprocessing import resource_tracker
from toolsmith.worlds.worker_pool import PreloadedSpawnContext
resource_tracker.ensure_running()  # started with spawnv_passfds too: before the patch
real = util.spawnv_passfds
def spawn_then_die(*args):
    real(*args)
    os._exit(0)
util.spawnv_passfds = spawn_then_die
if __name__ == "__main__":
    preloaded = sys.argv[1] == "preloaded"
    context = PreloadedSpawnContext() if preloaded else multiprocessing.get_context("spawn")
    context.Process(target=os.mkdir, args=(sys.argv[2],)).start()
"""


def _dies_at_spawn(kind: str, marker: Path) -> str:
    """Run :data:`DIES_AT_SPAWN_SCRIPT`; return what the parent and the child wrote to stderr."""
    done = subprocess.run(
        [sys.executable, "-c", DIES_AT_SPAWN_SCRIPT, kind, str(marker)],
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
        capture_output=True,
        text=True,
        timeout=120,  # the child holds the stderr pipe until it exits
        check=False,
    )
    return done.stderr


@pytest.mark.skipif(not LINUX, reason="the spawn start method's POSIX launcher")
def test_a_child_spawned_just_before_its_parent_dies_still_finds_its_bootstrap(
    tmp_path: Path,
) -> None:
    # multiprocessing's own spawn writes the bootstrap after the child starts: the child of a
    # parent killed in between reads an empty pipe (this is what the preloaded launcher fixes).
    err = _dies_at_spawn("stdlib", tmp_path / "stdlib")
    assert "EOFError" in err and not (tmp_path / "stdlib").exists()
    err = _dies_at_spawn("preloaded", tmp_path / "preloaded")
    assert "Traceback" not in err, err
    assert (tmp_path / "preloaded").is_dir()  # the child ran its target


@pytest.mark.skipif(not LINUX, reason="F_SETPIPE_SZ is Linux's")
def test_a_bootstrap_larger_than_a_pipe_grows_the_pipe_and_one_too_large_is_left_for_later() -> (
    None
):
    from toolsmith.worlds.worker_pool import _fit_pipe, _write_all

    read_end, write_end = os.pipe()
    try:
        assert _fit_pipe(write_end, 200_000)  # above the default 64 KiB
        payload = bytes(range(256)) * 781
        _write_all(write_end, payload)  # fits: does not block with nobody reading
        os.close(write_end)
        write_end = -1
        got = b""
        while chunk := os.read(read_end, 65536):
            got += chunk
        assert got == payload
        probe_r, probe_w = os.pipe()
        try:
            assert not _fit_pipe(probe_w, 2**40)  # beyond any pipe-max-size: written after start
        finally:
            os.close(probe_r)
            os.close(probe_w)
    finally:
        os.close(read_end)
        if write_end >= 0:
            os.close(write_end)
