"""Test helpers: the live processes below a pid, read from /proc, and waiting for them to go."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

GONE_WITHIN_S = 15.0
"""How long a test waits for a process to go before it fails (a bound, not a speed claim)."""


def alive(pid: int) -> bool:
    """Whether ``pid`` is a live process (a zombie counts as gone: it runs nothing)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return False
    return stat.rpartition(")")[2].split()[0] != "Z"


def descendants(pid: int) -> set[int]:
    """Return the pids of every live process below ``pid``, read from /proc."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rpartition(")")[2].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(entry.name))
    found, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.add(child)
            todo.append(child)
    return {p for p in found if alive(p)}


def wait_gone(pids: set[int], within_s: float = GONE_WITHIN_S) -> set[int]:
    """Poll until none of ``pids`` is alive or ``within_s`` passes; return those still alive."""
    deadline = time.monotonic() + within_s
    left = {p for p in pids if alive(p)}
    while left and time.monotonic() < deadline:
        time.sleep(0.1)
        left = {p for p in left if alive(p)}
    return left


def kill_all(pids: set[int]) -> None:
    """Clean up after a failing test: SIGKILL whatever is left."""
    for pid in pids:
        if alive(pid):
            os.kill(pid, signal.SIGKILL)
