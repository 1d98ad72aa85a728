"""Process pools whose workers never outlive the command that started them.

A worker of :func:`worker_pool` runs :func:`watch_parent` first. It ignores the signals a
terminal or a service manager sends to the whole process group (Ctrl-C's SIGINT, SIGTERM,
SIGHUP), so the parent alone decides how the pool stops; on Linux it asks the kernel for a
SIGKILL when its parent dies (``prctl(PR_SET_PDEATHSIG)``), and everywhere a daemon thread polls
``os.getppid()`` and ends the worker once the parent is gone. A parent killed with SIGKILL so
leaves no worker behind (and multiprocessing's resource tracker, which lives as long as someone
holds its pipe, ends with the last worker).

When the ``with`` body raises (a Ctrl-C, a stop signal turned into ``KeyboardInterrupt``, an
error), :func:`stop_pool` cancels the cases not started and kills the running workers at once,
instead of the executor's default of waiting for every queued case to finish. This module imports
only the standard library, so every package above ``worlds`` (and a planner caller) can use it.
"""

from __future__ import annotations

import ctypes
import io
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from multiprocessing import popen_spawn_posix, reduction, spawn, util
from multiprocessing.context import BaseContext, SpawnContext, SpawnProcess, set_spawning_popen
from multiprocessing.process import BaseProcess
from typing import Any, ParamSpec, TypeVar

logger = logging.getLogger(__name__)

P = ParamSpec("P")
T = TypeVar("T")

PR_SET_PDEATHSIG = 1
"""``prctl`` option (linux/prctl.h): the signal this process gets when its parent thread dies."""

GROUP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
"""Signals a worker ignores: sent to the whole group, they are the parent's to act on."""

EXIT_ORPHANED = 1
"""A worker's exit status when it ends because its parent is gone."""

PARENT_POLL_S = 1.0
"""How often a worker checks that its parent is alive."""

JOIN_TIMEOUT_S = 10.0
"""How long :func:`stop_pool` waits for each killed worker to be reaped."""


def die_with_parent(signum: int = signal.SIGKILL) -> bool:
    """Ask the kernel to send ``signum`` to this process when its parent dies (Linux only).

    The kernel watches the parent *thread* that created this process: a pool must be created
    (and submitted to) from a thread that lives as long as the pool, as the main thread does.

    Args:
        signum: The signal to receive.

    Returns:
        Whether the request was accepted (False off Linux or without ``prctl``).
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return False
    if prctl(PR_SET_PDEATHSIG, int(signum), 0, 0, 0) != 0:
        logger.debug("prctl(PR_SET_PDEATHSIG) failed: errno %d", ctypes.get_errno())
        return False
    return True


def start_parent_watch(parent_pid: int, interval_s: float = PARENT_POLL_S) -> threading.Thread:
    """Start a daemon thread that ends this process once its parent is no longer ``parent_pid``.

    An orphan is adopted by another process (init or a subreaper), so its ``getppid`` changes.
    This is the portable net under :func:`die_with_parent`.

    Args:
        parent_pid: The parent's pid when the process started.
        interval_s: Seconds between checks.

    Returns:
        The started thread.
    """

    def watch() -> None:
        while True:
            time.sleep(interval_s)
            if os.getppid() != parent_pid:
                os._exit(EXIT_ORPHANED)

    thread = threading.Thread(target=watch, name="parent-watch", daemon=True)
    thread.start()
    return thread


def watch_parent(parent_pid: int) -> None:
    """The pool workers' initializer: ignore group signals, and end when the parent dies.

    Args:
        parent_pid: The pid of the process that created the pool.
    """
    for signum in GROUP_SIGNALS:
        signal.signal(signum, signal.SIG_IGN)
    # The parent spawned this worker with the group signals blocked (:class:`_Pool`), so one
    # sent while it started is pending: ignored now, it is dropped when they are unblocked.
    signal.pthread_sigmask(signal.SIG_UNBLOCK, GROUP_SIGNALS)
    die_with_parent(signal.SIGKILL)
    # The parent may have died before the request above took effect: check once by hand.
    if os.getppid() != parent_pid:
        os._exit(EXIT_ORPHANED)
    start_parent_watch(parent_pid)


def stop_pool(pool: ProcessPoolExecutor) -> None:
    """Cancel the pool's pending work and kill its running workers now.

    Args:
        pool: The executor; it cannot be used afterwards.
    """
    # The executor has no public handle on its processes before Python 3.14
    # (terminate_workers); shutdown() drops the mapping, so take it first.
    processes = list((getattr(pool, "_processes", None) or {}).values())
    manager = getattr(pool, "_executor_manager_thread", None)
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.kill()  # SIGKILL: the workers ignore SIGTERM
    for process in processes:
        process.join(JOIN_TIMEOUT_S)
    if manager is not None:
        manager.join(JOIN_TIMEOUT_S)


class _PreloadedSpawnPopen(popen_spawn_posix.Popen):
    """The spawn start method with the child's bootstrap written before the child exists.

    multiprocessing's spawn starts the child and then writes what it needs to run (the
    preparation data and the pickled process) into its pipe: a parent killed between the two
    (SIGKILL, at any moment) leaves the child to read an empty pipe and print an ``EOFError``
    traceback. Here the bytes go into the pipe first (grown to fit when they exceed its
    capacity), so a started child always finds them; only bootstrap bytes larger than the
    largest pipe the kernel allows are written after the start, as multiprocessing does.
    """

    def _launch(self, process_obj: BaseProcess) -> None:
        from multiprocessing import resource_tracker

        # multiprocessing's private parts, which typeshed leaves out: the fds the child keeps
        # (pickled queues and locks add theirs through duplicate_for_child) and the name.
        fds: list[int] = self._fds  # type: ignore[attr-defined]
        tracker_fd = resource_tracker.getfd()
        if tracker_fd is None:
            raise OSError("multiprocessing's resource tracker did not start")
        fds.append(tracker_fd)
        data = io.BytesIO()
        set_spawning_popen(self)
        try:
            name = process_obj._name  # type: ignore[attr-defined]
            reduction.dump(spawn.get_preparation_data(name), data)
            reduction.dump(process_obj, data)
        finally:
            set_spawning_popen(None)
        payload = data.getvalue()
        parent_r = child_w = child_r = parent_w = -1
        try:
            parent_r, child_w = os.pipe()  # the parent's sentinel: readable once the child exits
            child_r, parent_w = os.pipe()  # the bootstrap, and the child's sentinel of its parent
            preloaded = _fit_pipe(parent_w, len(payload))
            if preloaded:
                _write_all(parent_w, payload)
            command = spawn.get_command_line(tracker_fd=tracker_fd, pipe_handle=child_r)
            fds.extend([child_r, child_w])
            executable: Any = spawn.get_executable()  # a str; typeshed says bytes
            self.pid = util.spawnv_passfds(executable, command, fds)
            self.sentinel = parent_r
            if not preloaded:
                _write_all(parent_w, payload)
        finally:
            close_fds: Callable[..., None] = util.close_fds  # type: ignore[attr-defined]
            kept = tuple(fd for fd in (parent_r, parent_w) if fd >= 0)
            self.finalizer = util.Finalize(self, close_fds, kept)
            for fd in (child_r, child_w):
                if fd >= 0:
                    os.close(fd)


def _fit_pipe(fd: int, size: int) -> bool:
    """Grow the pipe at ``fd`` to hold ``size`` bytes if it can; return whether they fit."""
    try:
        import fcntl  # POSIX only; F_GETPIPE_SZ and F_SETPIPE_SZ are Linux's

        if fcntl.fcntl(fd, fcntl.F_GETPIPE_SZ) >= size:
            return True
        return int(fcntl.fcntl(fd, fcntl.F_SETPIPE_SZ, size)) >= size
    except (ImportError, OSError, AttributeError):  # above pipe-max-size, or not Linux
        return False


def _write_all(fd: int, payload: bytes) -> None:
    """Write every byte of ``payload`` to ``fd``."""
    view = memoryview(payload)
    while view:
        view = view[os.write(fd, view) :]


class _PreloadedSpawnProcess(SpawnProcess):
    """A spawned process started by :class:`_PreloadedSpawnPopen`."""

    @staticmethod
    def _Popen(process_obj: BaseProcess) -> _PreloadedSpawnPopen:
        return _PreloadedSpawnPopen(process_obj)


class PreloadedSpawnContext(SpawnContext):
    """The spawn context whose children never start before their bootstrap is in their pipe.

    :func:`worker_pool` uses it in place of ``get_context("spawn")`` (POSIX).
    """

    Process = _PreloadedSpawnProcess


class _Pool(ProcessPoolExecutor):
    """An executor that starts its workers with the group signals blocked.

    The executor spawns a worker inside ``submit`` when it needs one. A Ctrl-C that reached a
    worker while it was still starting, before :func:`watch_parent` ignores it, killed it in its
    bootstrap with a traceback. The signal mask is inherited by the child, so a worker cannot
    take the signal before it ignores it; the parent gets any signal sent meanwhile as soon as
    ``submit`` returns.
    """

    def submit(self, fn: Callable[P, T], /, *args: P.args, **kwargs: P.kwargs) -> Future[T]:
        """Submit ``fn(*args, **kwargs)``, spawning any worker with the group signals blocked."""
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, GROUP_SIGNALS)
        try:
            return super().submit(fn, *args, **kwargs)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)


@contextmanager
def worker_pool(jobs: int, context: BaseContext | None = None) -> Iterator[ProcessPoolExecutor]:
    """A process pool of ``jobs`` workers that die with this process and stop at once on errors.

    Leaving the block normally waits for the submitted work, as the executor does; leaving it
    with an exception (``KeyboardInterrupt`` included) runs :func:`stop_pool` first.

    Args:
        jobs: Worker processes.
        context: The multiprocessing context (``get_context("spawn")``); None: the default.

    Yields:
        The executor.
    """
    if context is not None and context.get_start_method() == "spawn" and os.name == "posix":
        context = PreloadedSpawnContext()
    pool = _Pool(
        max_workers=jobs, mp_context=context, initializer=watch_parent, initargs=(os.getpid(),)
    )
    try:
        yield pool
    except BaseException:
        stop_pool(pool)
        raise
    pool.shutdown(wait=True)
