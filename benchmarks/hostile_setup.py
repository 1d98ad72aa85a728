"""The makings of hostile cases: damaged copies of real files, small file systems, shared inputs.

- :func:`with_bad_byte` and :func:`with_bom` damage a copy of a shipped file (one byte that is
  not UTF-8; a UTF-8 byte-order mark, which must be accepted).
- :func:`mount_tmpfs`, :func:`fill` and :func:`unmount` make a small tmpfs, full or read-only
  (we run as root, so ``chmod`` would not stop a write); when mounting is not permitted the
  case is skipped, never counted clean.
- :class:`Fixtures` builds, once and only when a case needs them, the small inputs the cases
  share: one- and two-scene suite folders cut from ``worlds/data/suites/retired/paper-sim``, a
  results file and a trace of real runs, scene sets and score tables from ``../shared/data``.
- The ``check_*`` functions make the looks after a run that say what was lost.
"""

from __future__ import annotations

import errno
import json
import os
import re
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = [
    "BOM",
    "REPO",
    "Fixtures",
    "Skip",
    "alive",
    "args",
    "check_cases_kept",
    "check_no_temp_files",
    "check_trace_stopped",
    "check_unchanged",
    "check_unchanged_tree",
    "count_cases",
    "descendants",
    "fill",
    "mount_tmpfs",
    "remount_read_only",
    "toolsmith_env",
    "unmount",
    "with_bad_byte",
    "with_bom",
]

REPO = Path(__file__).resolve().parent.parent
SUITES = REPO / "worlds" / "data" / "suites" / "retired"
"""The retired fixed-pair suites: small, fast scenes whose cases take seconds."""
SCENARIOS = REPO / "worlds" / "data" / "scenarios"
BOM = b"\xef\xbb\xbf"
BAD_BYTE = b"\xff"
"""Never valid anywhere in UTF-8."""
TEMP_NAME = re.compile(r"(\.tmp$)|(^tmp[\w-]{6,}$)")
"""Names a temporary file left behind has: ``*.tmp`` (ours) or ``tmpXXXXXXXX`` (tempfile's)."""

Check = Callable[[], str | None]


class Skip(Exception):
    """A case that cannot be built here; the message says why (it is counted as skipped)."""


def toolsmith_env() -> dict[str, str]:
    """Return the environment the command runs in: this checkout first on the import path."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH", "")]))
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("COLUMNS", "100")
    return env


def with_bad_byte(data: bytes, anchor: bytes | None = None) -> bytes:
    """Return ``data`` with one ``0xff`` byte inserted inside a word.

    Args:
        data: The file's bytes.
        anchor: Insert just after the first occurrence of this (default: inside the letter run
            nearest the middle of the file), so that the rest of the file is still well formed.

    Returns:
        The damaged bytes.
    """
    if anchor is not None and anchor in data:
        at = data.index(anchor) + len(anchor)
    else:
        letters = [m.start() + 1 for m in re.finditer(rb"[A-Za-z]{2}", data)]
        at = min(letters, key=lambda i: abs(i - len(data) // 2)) if letters else len(data) // 2
    return data[:at] + BAD_BYTE + data[at:]


def with_bom(data: bytes) -> bytes:
    """Return ``data`` with a UTF-8 byte-order mark in front (a valid UTF-8 file)."""
    return data if data.startswith(BOM) else BOM + data


def _run_quiet(argv: list[str]) -> subprocess.CompletedProcess[str]:
    """Run a system command (mount, umount) and return what it gave."""
    return subprocess.run(argv, capture_output=True, text=True, check=False, timeout=30)


def mount_tmpfs(folder: Path, size_kb: int = 512) -> None:
    """Mount a fresh tmpfs of ``size_kb`` KiB on ``folder`` (created if needed).

    Raises:
        Skip: Mounting is not permitted here (not root, or no tmpfs in this container).
    """
    folder.mkdir(parents=True, exist_ok=True)
    if shutil.which("mount") is None:
        raise Skip("cannot mount tmpfs: no mount command")
    done = _run_quiet(["mount", "-t", "tmpfs", "-o", f"size={size_kb}k", "tmpfs", str(folder)])
    if done.returncode != 0:
        raise Skip(f"cannot mount tmpfs: {done.stderr.strip() or done.returncode}")


def remount_read_only(folder: Path) -> None:
    """Make the tmpfs mounted on ``folder`` read-only (its files stay).

    Raises:
        Skip: Remounting is not permitted.
    """
    done = _run_quiet(["mount", "-o", "remount,ro", str(folder)])
    if done.returncode != 0:
        unmount(folder)
        raise Skip(f"cannot remount tmpfs read-only: {done.stderr.strip() or done.returncode}")


def unmount(folder: Path) -> None:
    """Unmount ``folder`` (lazily when a leftover process still uses it)."""
    if _run_quiet(["umount", str(folder)]).returncode != 0:
        _run_quiet(["umount", "-l", str(folder)])


def fill(folder: Path) -> None:
    """Fill the file system of ``folder`` to the last byte with a filler file."""
    chunk = b"\0" * 4096
    with open(folder / "filler.bin", "wb", buffering=0) as filler:
        try:
            while True:
                filler.write(chunk)
        except OSError as exc:
            if exc.errno != errno.ENOSPC:
                raise
    try:  # the last partial page
        with open(folder / "filler.bin", "ab", buffering=0) as filler:
            while True:
                filler.write(b"\0")
    except OSError as exc:
        if exc.errno != errno.ENOSPC:
            raise


def check_unchanged(path: Path) -> Check:
    """Return a check that ``path`` still holds the bytes (or is still the folder) it is now."""
    if path.is_dir():
        return check_unchanged_tree(path)
    before = path.read_bytes()

    def check() -> str | None:
        if not path.is_file():
            return f"the previous {path.name} is gone"
        now = path.read_bytes()
        if now != before:
            return f"the previous {path.name} was changed ({len(now)} bytes, was {len(before)})"
        return None

    return check


def _tree(folder: Path) -> dict[str, bytes]:
    """Return every file under ``folder`` (relative name -> bytes)."""
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def check_unchanged_tree(folder: Path) -> Check:
    """Return a check that ``folder`` holds the same files with the same bytes as now."""
    before = _tree(folder)

    def check() -> str | None:
        if not folder.is_dir():
            return f"the folder {folder.name} is gone"
        now = _tree(folder)
        changed = sorted(k for k in before.keys() | now.keys() if before.get(k) != now.get(k))
        if changed:
            return f"{folder.name}/ changed: {', '.join(changed[:4])}"
        return None

    return check


def check_no_temp_files(folder: Path) -> Check:
    """Return a check that no temporary file was left anywhere under ``folder``."""

    def check() -> str | None:
        left = [
            str(p.relative_to(folder))
            for p in folder.rglob("*")
            if p.is_file() and TEMP_NAME.search(p.name)
        ]
        return f"temporary files left: {', '.join(sorted(left)[:4])}" if left else None

    return check


def count_cases(path: Path) -> int:
    """Return how many case records the results file ``path`` holds (0 if unreadable)."""
    try:
        cases = json.loads(path.read_text(encoding="utf-8")).get("cases", [])
    except (OSError, ValueError, AttributeError):
        return 0
    return len(cases) if isinstance(cases, list) else 0


def check_cases_kept(path: Path, at_least: int = 1) -> Check:
    """Return a check that the results file ``path`` parses and keeps ``at_least`` cases."""

    def check() -> str | None:
        if not path.is_file():
            return f"the results file {path.name} is gone"
        kept = count_cases(path)
        return None if kept >= at_least else f"{path.name} keeps {kept} cases, not {at_least}"

    return check


def check_trace_stopped(trace: Path) -> Check:
    """Return a check that a stopped run's trace ends with a ``complete: false`` summary."""

    def check() -> str | None:
        if not trace.is_file():
            return f"no trace {trace.name}"
        last: dict[str, Any] = {}
        for line in trace.read_text(encoding="utf-8", errors="replace").splitlines():
            try:
                last = json.loads(line)
            except ValueError:
                return f"{trace.name} has a line that is not JSON"
        if last.get("event") != "summary" or last.get("complete") is not False:
            return f"{trace.name} does not end with a complete: false summary"
        if not trace.with_suffix(".summary.json").is_file():
            return f"no {trace.with_suffix('.summary.json').name}"
        return None

    return check


def _cut_suite(source: Path, names: list[str], out: Path, changes: dict[str, Any]) -> Path:
    """Copy the scenes ``names`` of suite ``source`` and a manifest listing only them."""
    out.mkdir(parents=True, exist_ok=True)
    manifest = json.loads((source / "manifest.json").read_text(encoding="utf-8"))
    scenes = [s for s in manifest["scenes"] if s["scenario"] in names]
    for scene in scenes:
        for key in ("file", "verification"):
            shutil.copy2(source / scene[key], out / scene[key])
    manifest.update(scenes=scenes, accepted=len(scenes), **changes)
    (out / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
    return out


class Fixtures:
    """The small real inputs cases share, each built once in ``root`` when first asked for.

    Args:
        root: A folder for them.
        shared: ``../shared/data`` when present, else None (cases needing it are skipped).
    """

    def __init__(self, root: Path, shared: Path | None) -> None:
        self.root = root
        self.shared_dir = shared
        self._made: dict[str, Path] = {}
        self._failed: dict[str, str] = {}

    def shared(self, *parts: str) -> Path:
        """Return a path under ``../shared/data``; skips the case when it is absent."""
        if self.shared_dir is None:
            raise Skip("../shared/data is absent")
        path = self.shared_dir.joinpath(*parts)
        if not path.exists():
            raise Skip(f"../shared/data/{'/'.join(parts)} is absent")
        return path

    def _once(self, name: str, make: Callable[[Path], Path]) -> Path:
        """Return fixture ``name``, making it with ``make(folder)`` the first time."""
        if name in self._failed:
            raise Skip(f"fixture {name} failed: {self._failed[name]}")
        if name not in self._made:
            try:
                self._made[name] = make(self.root / name)
            except (OSError, ValueError, KeyError, RuntimeError, subprocess.SubprocessError) as exc:
                self._failed[name] = str(exc)[:200]
                raise Skip(f"fixture {name} failed: {self._failed[name]}") from None
        return self._made[name]

    def toolsmith(self, argv: list[str], cwd: Path, timeout_s: float = 120) -> None:
        """Run ``toolsmith argv`` for a fixture; raise RuntimeError when it does not exit 0."""
        cwd.mkdir(parents=True, exist_ok=True)
        done = subprocess.run(
            [sys.executable, "-m", "toolsmith", *argv],
            cwd=cwd,
            env=toolsmith_env(),
            capture_output=True,
            text=True,
            check=False,
            timeout=timeout_s,
            stdin=subprocess.DEVNULL,
        )
        if done.returncode != 0:
            tail = done.stderr.strip().splitlines()[-1:] or [""]
            raise RuntimeError(f"toolsmith {argv[0]} exited {done.returncode}: {tail[0][:150]}")

    def suite1(self) -> Path:
        """A one-scene paper-sim folder (hit-02, about 4 s a case)."""
        return self._once(
            "suite1",
            lambda out: _cut_suite(SUITES / "paper-sim", ["paper-sim-hit-02"], out, {}),
        )

    def suite2(self) -> Path:
        """A two-scene paper-sim folder (hit-02 and hit-00)."""
        names = ["paper-sim-hit-00", "paper-sim-hit-02"]
        return self._once("suite2", lambda out: _cut_suite(SUITES / "paper-sim", names, out, {}))

    def built_suite(self) -> Path:
        """A folder `suite build --suite paper-sim --tools hit --per-tool 1` finds complete.

        Its scene is cut from the shipped suite, and its ``parameters.json`` is this code's, as
        a build by this code would have written it (a folder of verified scenes without one is
        refused by `suite build`).
        """

        def make(out: Path) -> Path:
            from toolsmith.executive.lab.frozen_parameters import (
                frozen_parameters,
                write_parameters,
            )

            cut = _cut_suite(SUITES / "paper-sim", ["paper-sim-hit-00"], out,
                             {"tools": ["hit"], "per_tool": 1})  # fmt: skip
            write_parameters(cut, frozen_parameters())
            return cut

        return self._once("built", make)

    def sim_results(self) -> Path:
        """A real `bench sim --budget 1` results file of :meth:`suite2` (two cases)."""

        def make(folder: Path) -> Path:
            out = folder / "sim2.json"
            self.toolsmith(
                ["bench", "sim", "--suite", str(self.suite2()), "--budget", "1", "--out", str(out)],
                folder,
            )
            return out

        return self._once("sim_results", make)

    def trace(self) -> Path:
        """A real trace of `run cooking-flip-eggs --budget 1`."""

        def make(folder: Path) -> Path:
            out = folder / "flip.jsonl"
            self.toolsmith(
                ["run", "cooking-flip-eggs", "--budget", "1", "--trace", str(out)], folder
            )
            return out

        return self._once("trace", make)

    def sets1(self) -> Path:
        """A scene-set folder holding the shipped flip example."""

        def make(folder: Path) -> Path:
            folder.mkdir(parents=True, exist_ok=True)
            shutil.copy2(self.shared("examples", "flip_example.json"), folder)
            return folder

        return self._once("sets1", make)

    def sets60(self) -> Path:
        """Sixty scene sets drawn by `bench sets` (a long `bench real --config h`)."""

        def make(folder: Path) -> Path:
            scores = str(self.shared("robogyver", "scores"))
            self.toolsmith(
                ["bench", "sets", "--scores", scores, "--out", str(folder / "sets")], folder
            )
            return folder / "sets"

        return self._once("sets60", make)

    def clouds2(self) -> Path:
        """A folder with two real scans (donut, popcorn)."""

        def make(folder: Path) -> Path:
            folder.mkdir(parents=True, exist_ok=True)
            for name in ("donut.ply", "popcorn.ply"):
                shutil.copy2(self.shared("real_scans", name), folder)
            return folder

        return self._once("clouds2", make)


def descendants(pid: int) -> list[int]:
    """Return the process ids of every live descendant of ``pid`` (from ``/proc``)."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text(encoding="ascii", errors="replace").rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if fields and fields[0] != "Z":
            children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    found: list[int] = []
    todo = [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found


def alive(pid: int) -> bool:
    """Return whether process ``pid`` runs (exists and is no zombie)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text(encoding="ascii", errors="replace")
    except OSError:
        return False
    return fields.rsplit(")", 1)[1].split()[0] != "Z"


def args(template: str, **values: object) -> list[str]:
    """Split a command-line template on spaces, then fill each word's ``{name}`` fields.

    Filling after splitting keeps a path with spaces one argument.
    """
    return [word.format(**values) for word in template.split()]
