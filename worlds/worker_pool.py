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
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from multiprocessing.context import BaseContext
from typing import ParamSpec, TypeVar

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
    pool = _Pool(
        max_workers=jobs, mp_context=context, initializer=watch_parent, initargs=(os.getpid(),)
    )
    try:
        yield pool
    except BaseException:
        stop_pool(pool)
        raise
    pool.shutdown(wait=True)
