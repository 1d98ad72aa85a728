"""The JSONL trace writer and reader: round trips, crashes, fsync, serialisation, bad files."""

from __future__ import annotations

import enum
import errno
import json
import logging
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from toolsmith.executive import trace as trace_module
from toolsmith.executive.errors import TraceError
from toolsmith.executive.trace import (
    NullTrace,
    TraceWriter,
    load_trace,
    read_trace,
    summary_path,
    to_json,
    without_wall_clock,
)
from toolsmith.worlds import files as files_module
from toolsmith.worlds.errors import FileAccessError


class FakeClock:
    """A clock that advances 0.5 s each time it is read."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        value = self.now
        self.now += 0.5
        return value


def test_events_and_summary_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "runs" / "run.jsonl"
    writer = TraceWriter(path, clock=FakeClock())
    writer.emit("tick", tick=0, changes={"Root": "RUNNING"})
    writer.emit("attempt", n=1, action_part="a", handle="b", outcome="success", t_wall=9.0)
    writer.close({"success": True, "reason": "goal reached"})
    events = read_trace(path)
    assert events == [
        {"event": "tick", "tick": 0, "changes": {"Root": "RUNNING"}, "t_wall": 0.5},
        {
            "event": "attempt",
            "n": 1,
            "action_part": "a",
            "handle": "b",
            "outcome": "success",
            "t_wall": 9.0,
        },
        {
            "event": "summary",
            "complete": True,
            "success": True,
            "reason": "goal reached",
            "t_wall": 1.5,
        },
    ]
    written = json.loads(summary_path(path).read_text())
    assert written == {"complete": True, "success": True, "reason": "goal reached", "t_wall": 1.5}
    assert summary_path(path) == tmp_path / "runs" / "run.summary.json"
    assert sorted(p.name for p in path.parent.iterdir()) == ["run.jsonl", "run.summary.json"]
    assert writer.closed


def test_lines_can_be_read_while_the_writer_is_open(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    synced: list[int] = []
    real_fsync = os.fsync

    def counting_fsync(fd: int) -> None:
        synced.append(fd)
        real_fsync(fd)

    monkeypatch.setattr(trace_module.os, "fsync", counting_fsync)
    path = tmp_path / "run.jsonl"
    writer = TraceWriter(path)
    writer.emit("tick", tick=3, changes={})
    assert synced == []  # ticks are flushed, not fsync'ed
    writer.emit("attempt", n=1, outcome="attach_failed")
    assert len(synced) == 1
    # While open, the lines are in the .partial file, which a reader of the trace finds.
    assert not path.exists()
    assert [e["event"] for e in read_trace(path)] == ["tick", "attempt"]
    writer.close({"success": False})
    assert len(synced) == 3  # the summary line and the summary file
    assert path.is_file() and not writer.partial_path.exists()


def test_a_full_disk_keeps_the_previous_trace(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "run.jsonl"
    path.write_text('{"event": "previous"}\n', encoding="utf-8")
    writer = TraceWriter(path)
    writer.emit("tick", tick=1, changes={})

    def full(fd: int) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(trace_module.os, "fsync", full)
    with pytest.raises(FileAccessError, match="cannot write the trace: the disk is full"):
        writer.emit("attempt", n=1, outcome="attach_failed")
    assert path.read_text(encoding="utf-8") == '{"event": "previous"}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.jsonl"]


def test_a_bom_before_the_first_line_is_skipped(tmp_path: Path) -> None:
    path = tmp_path / "run.jsonl"
    path.write_bytes(b'\xef\xbb\xbf{"event": "a"}\n{"event": "b"}\n')
    assert [e["event"] for e in read_trace(path)] == ["a", "b"]


def test_a_crash_inside_the_block_leaves_an_incomplete_summary(tmp_path: Path) -> None:
    path = tmp_path / "run.jsonl"
    with pytest.raises(RuntimeError, match="arm exploded"), TraceWriter(path) as writer:
        writer.emit("plan", n=1, actions=["(join-hammer a b)"])
        raise RuntimeError("arm exploded")
    events = read_trace(path)
    assert [e["event"] for e in events] == ["plan", "summary"]
    assert events[-1]["complete"] is False
    assert events[-1]["error"] == "RuntimeError: arm exploded"
    assert json.loads(summary_path(path).read_text())["complete"] is False


def test_ctrl_c_inside_the_block_is_recorded_and_goes_on(tmp_path: Path) -> None:
    path = tmp_path / "run.jsonl"
    with pytest.raises(KeyboardInterrupt), TraceWriter(path):
        raise KeyboardInterrupt
    assert read_trace(path)[-1]["error"] == "KeyboardInterrupt"


def test_leaving_the_block_without_a_summary_marks_the_trace_incomplete(tmp_path: Path) -> None:
    path = tmp_path / "run.jsonl"
    with TraceWriter(path) as writer:
        writer.emit("tick", tick=0, changes={})
    last = read_trace(path)[-1]
    assert last["complete"] is False
    assert last["error"] == "the run ended without a summary"


def test_a_closed_writer_inside_the_block_is_left_alone(tmp_path: Path) -> None:
    path = tmp_path / "run.jsonl"
    with TraceWriter(path) as writer:
        writer.close({"success": True})
    assert [e["event"] for e in read_trace(path)] == ["summary"]
    with pytest.raises(TraceError, match=r"run.jsonl: the trace is closed \(event 'tick'\)"):
        writer.emit("tick", tick=1, changes={})


def test_a_failing_summary_does_not_hide_the_runs_own_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    def refuse(path: Path, data: str | bytes) -> None:
        raise FileAccessError(f"cannot write {path}: disk full")

    monkeypatch.setattr(trace_module, "write_atomic", refuse)
    with (
        caplog.at_level(logging.ERROR, logger="toolsmith.executive.trace"),
        pytest.raises(ValueError, match="the real problem"),
        TraceWriter(tmp_path / "run.jsonl"),
    ):
        raise ValueError("the real problem")
    assert "disk full" in caplog.text


class Colour(enum.Enum):
    RED = "red"


@dataclass(frozen=True)
class Pair:
    action_part: str
    score: float


def test_numpy_non_finite_and_other_values_become_strict_json(tmp_path: Path) -> None:
    path = tmp_path / "run.jsonl"
    writer = TraceWriter(path)
    writer.emit(
        "scores",
        phi=np.float32(0.5),
        count=np.int64(3),
        ok=np.bool_(True),
        grid=np.array([[1.0, np.inf], [np.nan, -np.inf]]),
        inf=float("inf"),
        facts=frozenset({"b", "a"}),
        pose=(1, 2),
        colour=Colour.RED,
        file=Path("/x/y.json"),
        pair=Pair("spoon", float("-inf")),
        table={Colour.RED: 1, 2: np.float64(0.25)},
    )
    text = writer.partial_path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    event = read_trace(path)[0]
    assert event["phi"] == 0.5 and event["count"] == 3 and event["ok"] is True
    assert event["grid"] == [[1.0, "inf"], ["nan", "-inf"]]
    assert event["inf"] == "inf" and float(str(event["inf"])) == float("inf")
    assert event["facts"] == ["a", "b"]
    assert event["pose"] == [1, 2]
    assert event["colour"] == "red"
    assert event["file"] == "/x/y.json"
    assert event["pair"] == {"action_part": "spoon", "score": "-inf"}
    assert event["table"] == {"red": 1, "2": 0.25}


def test_a_value_without_json_form_names_the_field() -> None:
    with pytest.raises(TypeError, match=r"attempt\.measured\.gripper: a object has no JSON"):
        to_json({"gripper": object()}, "attempt.measured")
    with pytest.raises(TypeError, match=r"scores: a tuple key has no JSON form"):
        to_json({(1, 2): 3}, "scores")


def test_event_is_not_a_summary_field(tmp_path: Path) -> None:
    writer = TraceWriter(tmp_path / "run.jsonl")
    with pytest.raises(ValueError, match="'event' is the event's name"):
        writer.close({"event": "done"})


def test_an_unwritable_path_is_a_clear_error(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(FileAccessError, match=r"file/run\.jsonl: cannot write the trace: "):
        TraceWriter(blocker / "run.jsonl")
    with pytest.raises(FileAccessError, match="cannot write the trace: it is a folder"):
        TraceWriter(tmp_path)


def _full_disk(*args: object) -> int:
    raise OSError(errno.ENOSPC, "No space left on device")


def test_a_full_disk_while_streaming_is_one_line_naming_the_trace(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    writer = TraceWriter(tmp_path / "run.jsonl")
    monkeypatch.setattr(trace_module.os, "fsync", _full_disk)
    with pytest.raises(FileAccessError) as info:
        writer.emit("start", scenario="s", seed=0, budget=1, operator=None)
    assert str(info.value) == f"{tmp_path / 'run.jsonl'}: cannot write the trace: " + (
        "the disk is full (no space left on the device)"
    )


def test_a_full_disk_keeps_the_previous_summary_and_leaves_no_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "run.jsonl"
    with TraceWriter(path) as first:
        first.close({"success": True, "run": 1})
    before = summary_path(path).read_text()
    writer = TraceWriter(path)
    monkeypatch.setattr(files_module.os, "write", _full_disk)
    kept = r"run\.summary\.json: the disk is full.*the previous file is kept"
    with pytest.raises(FileAccessError, match=kept):
        writer.close({"success": False, "run": 2})
    assert summary_path(path).read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.jsonl", "run.summary.json"]


def test_a_truncated_last_line_is_skipped_and_logged(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    path = tmp_path / "run.jsonl"
    path.write_text('{"event": "tick", "tick": 0}\n\n{"event": "tick", "tick": 1}\n{"event": "ti')
    with caplog.at_level(logging.WARNING, logger="toolsmith.executive.trace"):
        contents = load_trace(path)
    assert [e["tick"] for e in contents.events] == [0, 1]
    assert contents.lines == (1, 3)
    assert contents.truncated_line == 4
    assert "run.jsonl:4: skipped a truncated last line" in caplog.text


def test_a_last_line_cut_inside_a_utf8_character_is_skipped(tmp_path: Path) -> None:
    path = tmp_path / "run.jsonl"
    whole = '{"event": "plan", "actions": ["é"]}\n'.encode()
    path.write_bytes(whole + whole[: whole.index("é".encode()) + 1])
    assert load_trace(path).truncated_line == 2


def test_a_corrupt_middle_line_names_file_and_line(tmp_path: Path) -> None:
    path = tmp_path / "run.jsonl"
    path.write_text('{"event": "tick", "tick": 0}\n{"event": tick}\n{"event": "summary"}\n')
    with pytest.raises(TraceError, match=r"run\.jsonl:2: corrupt trace line: Expecting value"):
        read_trace(path)


def test_a_line_that_is_not_an_event_names_file_and_line(tmp_path: Path) -> None:
    path = tmp_path / "run.jsonl"
    path.write_text('{"event": "tick"}\n[1, 2]\n')
    with pytest.raises(TraceError, match=r'run\.jsonl:2: expected an object with an "event"'):
        read_trace(path)
    path.write_text('{"tick": 0}\n')
    with pytest.raises(TraceError, match=r"run\.jsonl:1: expected an object"):
        read_trace(path)


def test_a_missing_trace_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(TraceError, match=r"nope\.jsonl: cannot read the trace: No such file"):
        read_trace(tmp_path / "nope.jsonl")


def test_null_trace_writes_nothing(tmp_path: Path) -> None:
    with NullTrace() as null:
        null.emit("tick", tick=0, changes={})
        null.close({"success": True})
    assert null.closed
    assert list(tmp_path.iterdir()) == []


def test_an_attempt_needs_a_known_outcome(tmp_path: Path) -> None:
    writer = TraceWriter(tmp_path / "run.jsonl")
    with pytest.raises(ValueError, match=r"attempt\.outcome: expected one of success, attach_f"):
        writer.emit("attempt", n=1, outcome="exploded")
    with pytest.raises(ValueError, match="an event needs a non-empty name"):
        writer.emit("")


def test_two_runs_compare_without_their_wall_clock_fields(tmp_path: Path) -> None:
    traces = []
    for name, clock in (("a.jsonl", FakeClock()), ("b.jsonl", lambda: 7.0)):
        writer = TraceWriter(tmp_path / name, clock=clock)
        writer.emit("plan", n=1, actions=["(grab a)"], seconds=0.1 if name == "a.jsonl" else 0.2)
        writer.close({"success": True, "wall_s": 3.0 if name == "a.jsonl" else 4.0})
        traces.append(read_trace(tmp_path / name))
    assert traces[0] != traces[1]
    assert (
        without_wall_clock(traces[0])
        == without_wall_clock(traces[1])
        == [
            {"event": "plan", "n": 1, "actions": ["(grab a)"]},
            {"event": "summary", "complete": True, "success": True},
        ]
    )


def test_a_bad_byte_in_a_middle_line_names_the_line_and_byte_offset(tmp_path: Path) -> None:
    path = tmp_path / "run.jsonl"
    first = b'{"event": "tick", "tick": 0}\n'
    path.write_bytes(first + b'{"event": "t\xffck"}\n{"event": "summary"}\n')
    at = len(first) + 12
    expected = rf"run\.jsonl:2: corrupt trace line: not UTF-8 text: byte 0xff at byte offset {at} "
    with pytest.raises(TraceError, match=expected) as info:
        read_trace(path)
    assert "\n" not in str(info.value)


def test_a_bad_byte_in_an_unfinished_last_line_is_a_write_cut_short(tmp_path: Path) -> None:
    path = tmp_path / "run.jsonl"
    path.write_bytes(b'{"event": "tick", "tick": 0}\n{"event": "t\xffck"')  # no newline yet
    contents = load_trace(path)
    assert [e["event"] for e in contents.events] == ["tick"]
    assert contents.truncated_line == 2


def test_a_bad_byte_in_a_finished_last_line_is_damage(tmp_path: Path) -> None:
    path = tmp_path / "run.jsonl"
    path.write_bytes(b'{"event": "tick", "tick": 0}\n{"event": "t\xffck"}\n')
    with pytest.raises(TraceError, match=r"run\.jsonl:2: corrupt trace line: .*at byte offset 41"):
        load_trace(path)


def test_a_newer_partial_beside_the_trace_is_pointed_out(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    path = tmp_path / "run.jsonl"
    path.write_text('{"event": "earlier"}\n', encoding="utf-8")
    live = tmp_path / "run.jsonl.partial"
    live.write_text('{"event": "killed"}\n', encoding="utf-8")
    os.utime(path, (1_000_000, 1_000_000))
    with caplog.at_level(logging.WARNING):
        assert [e["event"] for e in read_trace(path)] == ["earlier"]
    assert "a newer unfinished trace lies beside it" in caplog.text
