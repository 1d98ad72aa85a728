"""Every writing command refuses an unwritable output at once: one line, exit 2, nothing computed.

Each command gets three unwritable outputs: a folder where a file is meant (a file where a
folder is meant, for the commands that write into a folder), a path under a plain file, and a
read-only folder. Root writes through ``chmod``, so the read-only folder is simulated by making
the write probe fail with ``EACCES`` (and also made real with ``chmod`` when not running as
root). The work each command would do first is replaced by a function that fails the test, so a
check that came after the work would show.
"""

from __future__ import annotations

import errno
import importlib
import os
import stat
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from toolsmith.executive.cli.main import main
from toolsmith.perception.io.ply import write_ply
from toolsmith.worlds import files as files_module
from toolsmith.worlds.scenario import DEFAULT_SCENARIO

RESULTS = Path(__file__).resolve().parents[3] / "benchmarks" / "results"


@dataclass(frozen=True)
class Writer:
    """A command that writes: its argv around the output, and the work that must not start."""

    name: str
    argv: Callable[[Path, str], list[str]]
    """(tmp_path, the output path) -> the arguments."""
    forbidden: tuple[str, ...]
    """``module:attribute`` of the work that must not run before the output is checked."""
    folder: bool = False
    """Whether the output is a folder (else a file)."""
    option: str = "--out"


def _real(tmp: Path, out: str) -> list[str]:
    return ["bench", "real", "--sets", str(tmp), "--pddl", str(tmp), "--scores", str(tmp),
            "--out", out]  # fmt: skip


def _score(tmp: Path, out: str) -> list[str]:
    return ["score", "--clouds", str(tmp), "--spectra", str(tmp / "s.csv"), "--out", out]


WRITERS = (
    Writer(
        "bench real",
        _real,
        (
            "toolsmith.planner.scene_sets:find_scene_sets",
            "toolsmith.executive.lab.real_bench:run_real_benchmark",
        ),
    ),
    Writer(
        "bench sim",
        lambda tmp, out: ["bench", "sim", "--suite", str(tmp), "--out", out],
        (
            "toolsmith.executive.lab.bench_sim:list_scenes",
            "toolsmith.executive.lab.sim_sweep:start_sweep",
            "toolsmith.executive.lab.sim_sweep:run_sweep",
        ),
    ),
    Writer(
        "bench sets",
        lambda tmp, out: ["bench", "sets", "--scores", str(tmp), "--out", out],
        ("toolsmith.planner.scene_sets:generate_scene_sets",),
        folder=True,
    ),
    Writer(
        "features",
        lambda tmp, out: ["features", "--clouds", str(tmp), "--out", out],
        ("toolsmith.perception.io.esf_csv:write_features_csv",),
    ),
    Writer(
        "score",
        _score,
        (
            "toolsmith.executive.live_scores:mean_spectra",
            "toolsmith.executive.live_scores:score_objects",
        ),
        folder=True,
    ),
    Writer(
        "train",
        lambda tmp, out: ["train", "--config", "fast", "--out", out],
        ("toolsmith.perception.training:train_perception",),
        folder=True,
    ),
    Writer(
        "snapshot",
        lambda tmp, out: ["snapshot", DEFAULT_SCENARIO, "--out", out],
        ("toolsmith.worlds.snapshot:save_snapshot",),
    ),
    Writer(
        "tree",
        lambda tmp, out: ["tree", "--out", out],
        ("toolsmith.executive.trees.run_tree:create_run_tree",),
    ),
    Writer(
        "report",
        lambda tmp, out: ["report", str(RESULTS / "sim_bench_sample.json"), "--out", out],
        (
            "toolsmith.executive.lab.report:load_results",
            "toolsmith.executive.lab.report_plots:write_plots",
        ),
    ),
    Writer(
        "run",
        lambda tmp, out: ["run", "--trace", out],
        (
            "toolsmith.executive.live_scores:load_components",
            "toolsmith.executive.runner:run_scenario",
        ),
        option="--trace",
    ),
    Writer(
        "suite build",
        lambda tmp, out: ["suite", "build", "--per-tool", "1", "--out", out],
        ("toolsmith.executive.lab.suite_build:build_suite",),
        folder=True,
    ),
    Writer(
        "suite faults",
        lambda tmp, out: ["suite", "faults", "--from", str(tmp), "--out", out],
        (
            "toolsmith.executive.lab.suite_faults:read_source",
            "toolsmith.executive.lab.suite_faults:build_fault_suite",
            "toolsmith.executive.live_scores:load_components",
        ),
        folder=True,
    ),
    Writer(
        "suite verify",
        lambda tmp, out: ["suite", "verify", str(tmp), "--out", out],
        ("toolsmith.executive.lab.suite_verify:reverify_suite",),
    ),
)


def _forbid(monkeypatch: pytest.MonkeyPatch, targets: tuple[str, ...]) -> list[str]:
    """Replace each target with a function that records the call; return the record."""
    called: list[str] = []
    for target in targets:
        module_name, attribute = target.split(":")
        module = importlib.import_module(module_name)
        assert hasattr(module, attribute), target

        def refuse(*args: object, _target: str = target, **kwargs: object) -> None:
            called.append(_target)
            raise AssertionError(f"{_target} ran before the output was checked")

        monkeypatch.setattr(module, attribute, refuse)
    return called


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _assert_refused(code: int, out: str, err: str, called: list[str], message: str) -> None:
    assert called == [], err
    assert code == 2, err
    assert out == ""
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith("toolsmith: error: "), err
    assert message in err, err


@pytest.fixture
def inputs(tmp_path: Path) -> Path:
    """An empty folder the commands take as their input (never read: the output fails first)."""
    folder = tmp_path / "in"
    folder.mkdir()
    return folder


@pytest.mark.parametrize("writer", WRITERS, ids=[w.name for w in WRITERS])
def test_the_wrong_kind_of_path_is_refused_before_any_work(
    writer: Writer,
    inputs: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    called = _forbid(monkeypatch, writer.forbidden)
    if writer.folder:
        target = tmp_path / "out.txt"
        target.write_text("a file, not a folder\n")
        expected = f"{writer.option} {target}: is a file; expected a folder"
    else:
        target = tmp_path / "out.json"
        target.mkdir()
        expected = f"{writer.option} {target}: is a folder; expected a file name"
    _assert_refused(*_run(writer.argv(inputs, str(target)), capsys), called, expected)
    assert set(tmp_path.iterdir()) == {inputs, target}
    assert (
        target.read_text() == "a file, not a folder\n"
        if writer.folder
        else not any(target.iterdir())
    )


@pytest.mark.parametrize("writer", WRITERS, ids=[w.name for w in WRITERS])
def test_a_path_under_a_plain_file_is_refused_before_any_work(
    writer: Writer,
    inputs: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    called = _forbid(monkeypatch, writer.forbidden)
    blocker = tmp_path / "plain"
    blocker.write_text("x\n")
    target = blocker / "deeper" / ("out" if writer.folder else "out.json")
    expected = f"{writer.option} {target}: {blocker} is a file, not a folder"
    _assert_refused(*_run(writer.argv(inputs, str(target)), capsys), called, expected)
    assert blocker.read_text() == "x\n"


def _refuse_probe(*args: object, **kwargs: object) -> None:
    raise PermissionError(errno.EACCES, "Permission denied")


@pytest.mark.parametrize("writer", WRITERS, ids=[w.name for w in WRITERS])
def test_a_read_only_folder_is_refused_before_any_work(
    writer: Writer,
    inputs: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    called = _forbid(monkeypatch, writer.forbidden)
    locked = tmp_path / "locked"
    locked.mkdir()
    target = locked / ("out" if writer.folder else "out.json")
    # Root writes whatever the mode says: the probe's refusal stands for a read-only folder.
    monkeypatch.setattr(files_module.tempfile, "TemporaryFile", _refuse_probe)
    expected = f"{writer.option} {target}: cannot write into {locked}: permission denied"
    _assert_refused(*_run(writer.argv(inputs, str(target)), capsys), called, expected)
    assert list(locked.iterdir()) == []


@pytest.fixture
def read_only(tmp_path: Path) -> Iterator[Path]:
    """A folder with mode 0o555 (given back its write bit afterwards, so pytest can remove it)."""
    folder = tmp_path / "locked"
    folder.mkdir()
    folder.chmod(stat.S_IRUSR | stat.S_IXUSR | stat.S_IRGRP | stat.S_IXGRP)
    yield folder
    folder.chmod(stat.S_IRWXU)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only folder")
@pytest.mark.parametrize("writer", WRITERS, ids=[w.name for w in WRITERS])
def test_a_real_read_only_folder_is_refused_before_any_work(
    writer: Writer,
    inputs: Path,
    read_only: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    called = _forbid(monkeypatch, writer.forbidden)
    target = read_only / ("out" if writer.folder else "out.json")
    expected = f"{writer.option} {target}: cannot write into {read_only}: permission denied"
    _assert_refused(*_run(writer.argv(inputs, str(target)), capsys), called, expected)


def test_a_run_whose_summary_file_is_a_folder_is_refused_before_the_models_load(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    called = _forbid(monkeypatch, ("toolsmith.executive.live_scores:load_components",))
    (tmp_path / "hit.summary.json").mkdir()
    trace = tmp_path / "hit.jsonl"
    expected = f"--trace (its summary) {tmp_path / 'hit.summary.json'}: is a folder"
    _assert_refused(*_run(["run", "--trace", str(trace)], capsys), called, expected)
    assert not trace.exists()


def test_a_report_whose_plot_is_a_folder_is_refused_before_any_plot_is_drawn(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    called = _forbid(monkeypatch, ("toolsmith.executive.lab.report_plots:write_plots",))
    plot = tmp_path / "r_nodes_expanded.png"
    plot.mkdir()
    out = tmp_path / "r.md"
    argv = ["report", str(RESULTS / "sim_bench_sample.json"), "--out", str(out)]
    _assert_refused(*_run(argv, capsys), called, f"--out (its plot) {plot}: is a folder")
    assert not out.exists()


def test_suite_verify_update_refuses_a_suite_it_cannot_write_into(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    called = _forbid(monkeypatch, ("toolsmith.executive.lab.suite_verify:reverify_suite",))
    suite = tmp_path / "suite"
    suite.mkdir()
    out = tmp_path / "report.json"
    probe = files_module.tempfile.TemporaryFile

    def refuse_in_suite(*args: object, dir: Path | None = None, **kwargs: object) -> object:
        if dir is not None and Path(dir) == suite:
            _refuse_probe()
        return probe(*args, dir=dir, **kwargs)  # type: ignore[call-overload]

    monkeypatch.setattr(files_module.tempfile, "TemporaryFile", refuse_in_suite)
    argv = ["suite", "verify", str(suite), "--update", "--out", str(out)]
    expected = f"--update: SUITE {suite}: cannot write into {suite}: permission denied"
    _assert_refused(*_run(argv, capsys), called, expected)


def _full_disk(*args: object) -> int:
    raise OSError(errno.ENOSPC, "No space left on device")


def test_features_on_a_full_disk_keep_the_previous_table_and_leave_no_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    clouds = tmp_path / "clouds"
    clouds.mkdir()
    rng = np.random.default_rng(0)
    write_ply(clouds / "box.ply", rng.uniform(-0.05, 0.05, (800, 3)) * [1.0, 0.5, 0.2])
    out = tmp_path / "esf.csv"
    out.write_text("the previous table\n")
    monkeypatch.setattr(files_module.os, "write", _full_disk)
    code, printed, err = _run(["features", "--clouds", str(clouds), "--out", str(out)], capsys)
    assert code == 2 and printed == ""
    assert err == (
        f"toolsmith: error: cannot write {out}: the disk is full (no space left on the "
        "device); the previous file is kept\n"
    )
    assert out.read_text() == "the previous table\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clouds", "esf.csv"]
