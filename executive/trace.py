"""Run traces: one JSON object a line (JSONL), so that a crash or an abort leaves a readable file.

Every line is an object with an ``"event"`` field and a ``"t_wall"`` field (seconds since the
writer was opened, rounded to the millisecond). The runner emits the events of :data:`EVENTS`;
``toolsmith replay`` reads them back with :func:`load_trace`.

Values are converted to strict JSON by :func:`to_json`: numpy scalars and arrays become numbers
and lists, tuples lists, sets sorted lists, enums their value, paths strings and dataclasses
objects. JSON has no NaN or infinity, so non-finite floats are written as the strings ``"nan"``,
``"inf"`` and ``"-inf"`` (``float()`` reads them back); ``read_trace`` leaves them as strings.

Every line is flushed when written, and the lines of :data:`FSYNC_EVENTS` are also ``os.fsync``'ed,
so another process (or a crash) sees them at once. :meth:`TraceWriter.close` writes the final
``"summary"`` line and the same object, without the ``event`` field, to
``<trace>.summary.json`` atomically (:func:`toolsmith.worlds.files.write_atomic`). A trace or
summary that cannot be written is one :class:`~toolsmith.worlds.errors.FileAccessError` naming the
file and the reason (a full disk, a folder in the way).

While the run goes on, the lines go to ``<trace>.partial`` (:func:`partial_path`), which is renamed
over the trace when it closes (also when the run is stopped, with ``complete: false``), so the
previous run's trace stays whole until this one is, and a trace that cannot be written (a full
disk) is removed, leaving the previous one. A process killed outright leaves the ``.partial``
file: ``replay`` reads it as it reads a trace cut short.
"""

from __future__ import annotations

import dataclasses
import enum
import errno
import json
import logging
import math
import os
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path, PurePath
from types import TracebackType
from typing import Protocol

import numpy as np

from toolsmith.executive.errors import TraceError
from toolsmith.planner.construction import Outcome
from toolsmith.worlds.errors import FileAccessError
from toolsmith.worlds.files import UTF8_BOM, reason, write_atomic

logger = logging.getLogger(__name__)

EVENTS: Mapping[str, str] = {
    "start": "scenario: str, seed: int | None, budget: int | None, operator: str | None",
    "tree": "tick: int, tree: {name, type, children: [...]} (at start and after a subtree swap)",
    "tick": "tick: int, changes: {behaviour name: RUNNING | SUCCESS | FAILURE | INVALID}",
    "perception": "what perception found (objects, materials, ...), free-form",
    "scores": "the feature scores of the candidate pairs, free-form",
    "plan": "n: int, actions: [str], trust: bool, phi: float | None, expanded: int, seconds",
    "attempt": "n, action_part, handle, trust, phi, outcome, measured: {...}, t_sim, t_wall, "
    "kind: rule | construction | execution | vetoed | '' (a success), recoveries: int",
    "repair": "n: int, released: bool, reason: str (after a failed attempt, before replanning)",
    "recovery": "n, retry: int, step: str, kind: execution, reason, released: bool, "
    "release_reason, moved: str | None, spot: [x, y] | None, why: str, move_success, "
    "move_reason, arrived: bool | None (the camera saw the moved object at its spot), "
    "retried: bool (a plan started again after an execution failure)",
    "neighbourhood": "n: int, objects: [{object, prop}] (perceived objects in a prop's area)",
    "trajectory": "skill: str, duration_s: float",
    "summary": "success, reason, failed_attempts, nodes_expanded, wall_s, sim_s, complete",
}
"""The event vocabulary: name -> its fields. ``emit`` accepts other names too."""

FSYNC_EVENTS = frozenset({"start", "plan", "attempt", "recovery", "summary"})
"""Events whose line is ``os.fsync``'ed as well as flushed (the rare, important ones)."""

WALL_CLOCK_FIELDS = ("t_wall", "seconds", "wall_s", "phases_wall_s")
"""Fields that measure wall-clock time and so differ between two runs of the same seed."""

JSONValue = None | bool | int | float | str | list["JSONValue"] | dict[str, "JSONValue"]


def summary_path(trace_path: Path) -> Path:
    """Return the summary file of a trace: ``run.jsonl`` -> ``run.summary.json``."""
    return trace_path.with_suffix(".summary.json")


def partial_path(trace_path: Path) -> Path:
    """Return where a trace is written until it closes: ``run.jsonl`` -> ``run.jsonl.partial``."""
    return trace_path.with_name(trace_path.name + ".partial")


def to_json(value: object, where: str = "value") -> JSONValue:
    """Return ``value`` as strict JSON data (see the module docstring for the conversions).

    Args:
        value: what to convert.
        where: the field's name, for the error message.

    Returns:
        Nested dicts, lists, strings, numbers, booleans and None; no NaN or infinity.

    Raises:
        TypeError: on a value (or a mapping key) that has no JSON form.
    """
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else _non_finite(value)
    if isinstance(value, np.generic | np.ndarray):
        return to_json(value.tolist(), where)
    if isinstance(value, enum.Enum):
        return to_json(value.value, where)
    if isinstance(value, PurePath):
        return str(value)
    if isinstance(value, Mapping):
        return {_key(k, where): to_json(v, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_json(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, set | frozenset):
        items = [to_json(v, f"{where}{{}}") for v in value]
        return sorted(items, key=lambda item: json.dumps(item, sort_keys=True))
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
        return to_json(fields, where)
    raise TypeError(f"{where}: a {type(value).__name__} has no JSON form")


def _non_finite(value: float) -> str:
    """Return NaN and the infinities as the strings ``float()`` reads back."""
    if math.isnan(value):
        return "nan"
    return "inf" if value > 0 else "-inf"


def _key(key: object, where: str) -> str:
    """Return a mapping key as a JSON object key (strings, numbers and enums only)."""
    if isinstance(key, enum.Enum):
        key = key.value
    if isinstance(key, str):
        return key
    if isinstance(key, bool | int | float | np.integer | np.floating):
        return str(key)
    raise TypeError(f"{where}: a {type(key).__name__} key has no JSON form")


class Trace(Protocol):
    """What the runner writes a trace through: :class:`TraceWriter` or :class:`NullTrace`."""

    def emit(self, event: str, **fields: object) -> None:
        """Write one event."""

    def close(self, summary: Mapping[str, object]) -> None:
        """Write the summary and close."""


class TraceWriter:
    """Writes a JSONL trace, one flushed line an event, and a summary file when closed.

    Use it as a context manager: when the block raises, a summary with ``"complete": false`` and
    the error is written before the exception goes on.

    Args:
        path: the trace file (its parent folders are created).
        clock: seconds from an arbitrary origin, for ``t_wall`` (tests pass a fake one).

    Raises:
        FileAccessError: when the file cannot be created (the path and the reason named).
    """

    def __init__(self, path: Path, clock: Callable[[], float] = time.monotonic) -> None:
        self.path = Path(path)
        self.summary_path = summary_path(self.path)
        self.partial_path = partial_path(self.path)
        self._clock = clock
        self._start = clock()
        self._lock = threading.Lock()
        self._closed = False
        if self.path.is_dir():
            raise _cannot_write(self.path, IsADirectoryError(errno.EISDIR, "Is a directory"))
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = self.partial_path.open("w", encoding="utf-8")
        except OSError as exc:
            raise _cannot_write(self.path, exc) from None

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has run."""
        return self._closed

    def elapsed_s(self) -> float:
        """Return the seconds since the writer was opened, rounded to the millisecond."""
        return round(self._clock() - self._start, 3)

    def emit(self, event: str, **fields: object) -> None:
        """Write one event line and flush it (and fsync it for :data:`FSYNC_EVENTS`).

        ``t_wall`` is added unless the caller gives one (an attempt's own time, say).

        Args:
            event: the event's name, for example ``"tick"`` or ``"attempt"``.
            **fields: the event's fields; converted by :func:`to_json`.

        Raises:
            ValueError: on an empty name, or an attempt whose outcome is not one of
                :class:`~toolsmith.planner.construction.Outcome`.
            TypeError: when a field has no JSON form.
            TraceError: when the trace is closed.
            FileAccessError: when the write fails (a full disk, say).
        """
        if not event:
            raise ValueError("an event needs a non-empty name")
        if event == "attempt" and fields.get("outcome") not in {o.value for o in Outcome}:
            raise ValueError(
                f"attempt.outcome: expected one of {', '.join(Outcome)}, "
                f"got {fields.get('outcome')!r}"
            )
        record = self._record(event, fields)
        with self._lock:
            self._write(record, sync=event in FSYNC_EVENTS)

    def close(self, summary: Mapping[str, object]) -> None:
        """Write the ``summary`` event, close the trace and write the summary file atomically.

        Args:
            summary: the run's summary; ``complete`` defaults to true.

        Raises:
            TraceError: when the trace is already closed.
            FileAccessError: when a write fails (the trace or the summary file named).
        """
        record = self._record("summary", {"complete": True, **summary})
        body = {k: v for k, v in record.items() if k != "event"}
        with self._lock:
            self._write(record, sync=True)
            self._closed = True
            try:
                self._file.close()
            except OSError as exc:
                self._discard()
                raise _cannot_write(self.path, exc) from None
            # The summary first, then the trace: a failure leaves the previous pair together.
            try:
                write_atomic(self.summary_path, json.dumps(body, indent=1, allow_nan=False) + "\n")
            except FileAccessError:
                self._discard()
                raise
            try:
                os.replace(self.partial_path, self.path)
            except OSError as exc:
                self._discard()
                raise _cannot_write(self.path, exc) from None

    def __enter__(self) -> TraceWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        if self._closed:
            return
        if exc is None:
            self.close({"complete": False, "error": "the run ended without a summary"})
            return
        error = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
        try:
            self.close({"complete": False, "error": error})
        except (TraceError, FileAccessError, TypeError) as failure:
            # The run's own exception matters more: log this one and let that one go on.
            logger.error("%s: could not write the summary: %s", self.path, failure)

    def _record(self, event: str, fields: Mapping[str, object]) -> dict[str, JSONValue]:
        """Return the event as JSON data, with ``t_wall`` unless the caller gave one."""
        if "event" in fields:
            raise ValueError(f"{event}: 'event' is the event's name, not a field")
        record: dict[str, JSONValue] = {"event": event}
        for name, value in fields.items():
            record[name] = to_json(value, f"{event}.{name}")
        record.setdefault("t_wall", self.elapsed_s())
        return record

    def _write(self, record: Mapping[str, JSONValue], sync: bool) -> None:
        """Write one line (the caller holds the lock)."""
        if self._closed:
            raise TraceError(f"{self.path}: the trace is closed (event {record['event']!r})")
        line = json.dumps(record, allow_nan=False, ensure_ascii=False) + "\n"
        try:
            self._file.write(line)
            self._file.flush()
            if sync:
                os.fsync(self._file.fileno())
        except OSError as exc:
            # A trace that cannot be written whole is dropped; the previous one stays.
            self._closed = True
            self._discard()
            raise _cannot_write(self.path, exc) from None

    def _discard(self) -> None:
        """Close and remove the partial trace (after a failed write), keeping the previous one."""
        try:
            self._file.close()
        except OSError:
            logger.debug("%s: the partial trace could not be flushed", self.partial_path)
        self.partial_path.unlink(missing_ok=True)


def _reason(exc: OSError) -> str:
    """Return an OS error's reason without repeating the path."""
    return exc.strerror or str(exc)


def _cannot_write(path: Path, exc: OSError) -> FileAccessError:
    """Return the one-line error of a trace that cannot be written (the path and the reason)."""
    return FileAccessError(f"{path}: cannot write the trace: {reason(exc)}")


class NullTrace:
    """A trace that writes nothing, for runs without ``--trace`` (same interface as the writer)."""

    closed = False

    def emit(self, event: str, **fields: object) -> None:
        """Do nothing."""

    def close(self, summary: Mapping[str, object]) -> None:
        """Do nothing but remember that the trace is closed."""
        self.closed = True

    def __enter__(self) -> NullTrace:
        return self

    def __exit__(self, *exc_info: object) -> None:
        return


@dataclass(frozen=True)
class TraceContents:
    """A trace as read back.

    Attributes:
        path: the trace file.
        events: the events in file order.
        lines: each event's line number (1-based), for error messages.
        truncated_line: the number of a last line that was cut short and skipped, else None.
    """

    path: Path
    events: tuple[dict[str, object], ...]
    lines: tuple[int, ...]
    truncated_line: int | None

    def where(self, index: int) -> str:
        """Return ``file:line`` of the event at ``index``."""
        return f"{self.path}:{self.lines[index]}"


def load_trace(path: Path) -> TraceContents:
    """Read a trace, skipping (and logging) a last line cut short by a crash.

    A trace still being written (or left by a process killed outright) is its ``.partial``
    file (:func:`partial_path`), read when ``path`` itself is not there; a leading byte-order
    mark is allowed.

    Args:
        path: the trace file.

    Returns:
        The events with their line numbers.

    Raises:
        TraceError: when the file cannot be read, or a line that ends in its newline (every
            line but an unfinished last one, a write cut short, which is skipped) is not UTF-8
            (the byte offset in the file named) or not a JSON object with a string ``event``
            (file and line named).
    """
    path = Path(path)
    live = partial_path(path)
    if not path.exists() and live.is_file():
        path = live
    elif live.is_file() and path.is_file() and live.stat().st_mtime > path.stat().st_mtime:
        logger.warning(
            "%s: a newer unfinished trace lies beside it, %s (a run still going, or one "
            "killed outright); this is the earlier run's",
            path,
            live,
        )
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise TraceError(f"{path}: cannot read the trace: {_reason(exc)}") from exc
    bom = len(UTF8_BOM) if data.startswith(UTF8_BOM) else 0
    raw_lines = data[bom:].split(b"\n")
    numbered: list[tuple[int, int, bytes]] = []
    offset = bom
    for i, raw in enumerate(raw_lines):
        if raw.strip():
            numbered.append((i + 1, offset, raw))
        offset += len(raw) + 1
    # Only a last line without its newline can be a write cut short; a finished line that does
    # not parse is damage, wherever it is.
    unfinished = len(raw_lines)
    events: list[dict[str, object]] = []
    lines: list[int] = []
    truncated: int | None = None
    for position, (number, start, raw) in enumerate(numbered):
        try:
            event = _parse_line(raw, start)
        except ValueError as exc:
            if position < len(numbered) - 1 or number != unfinished:
                raise TraceError(f"{path}:{number}: corrupt trace line: {exc}") from exc
            logger.warning("%s:%d: skipped a truncated last line", path, number)
            truncated = number
            continue
        if not isinstance(event, dict) or not isinstance(event.get("event"), str):
            raise TraceError(f'{path}:{number}: expected an object with an "event" string')
        events.append(event)
        lines.append(number)
    return TraceContents(path, tuple(events), tuple(lines), truncated)


def _parse_line(raw: bytes, start: int) -> object:
    """Decode and parse one line that starts at byte ``start`` of the file.

    Raises:
        ValueError: The line is not UTF-8 (the byte and its offset in the file named) or not
            JSON.
    """
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        byte = raw[exc.start : exc.start + 1].hex()
        raise ValueError(
            f"not UTF-8 text: byte 0x{byte} at byte offset {start + exc.start} ({exc.reason})"
        ) from None
    try:
        result: object = json.loads(text)
    except RecursionError:
        raise ValueError("nested too deeply to read as JSON") from None
    return result


def read_trace(path: Path) -> list[dict[str, object]]:
    """Return a trace's events (see :func:`load_trace`, which also gives line numbers).

    Raises:
        TraceError: as :func:`load_trace`.
    """
    return list(load_trace(path).events)


def without_wall_clock(events: list[dict[str, object]]) -> list[dict[str, object]]:
    """Return the events without their :data:`WALL_CLOCK_FIELDS`, to compare two runs' traces."""
    return [{k: v for k, v in e.items() if k not in WALL_CLOCK_FIELDS} for e in events]
