"""An interrupted ``bench real`` writes every case finished before the interrupt."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from rich.console import Console

from toolsmith.executive.lab import real_bench
from toolsmith.planner import benchmark
from toolsmith.planner.benchmark import BenchmarkOptions
from toolsmith.planner.scene_sets import find_scene_sets


def test_a_ctrl_c_in_the_second_case_keeps_the_first(
    shared_data: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    real_case = benchmark.run_case
    calls: list[str] = []

    def interrupted_second(*args: object, **kwargs: object) -> object:
        calls.append("case")
        if len(calls) == 2:
            raise KeyboardInterrupt  # as Ctrl-C, or SIGTERM through StopSignals, would
        return real_case(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(benchmark, "run_case", interrupted_second)
    options = BenchmarkOptions(
        shared_data / "robogyver" / "pddl", shared_data / "robogyver" / "scores", ("fs+h",)
    )
    scenes = find_scene_sets(shared_data / "examples")
    out = tmp_path / "results.json"
    header = real_bench.real_header(options, ("sets", "pddl", "scores"), None, 1)
    with pytest.raises(KeyboardInterrupt):
        # jobs 1: the cases run in this process, so the interrupt lands between two of them
        real_bench.run_real_benchmark(scenes, options, 1, out, header, Console(quiet=True))
    saved = json.loads(out.read_text())
    assert saved["complete"] is False
    assert len(saved["cases"]) == 1 and saved["cases"][0]["config"] == "fs+h"


def test_a_stop_before_any_case_finished_leaves_the_previous_file(
    shared_data: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def interrupted(*args: object, **kwargs: object) -> object:
        raise KeyboardInterrupt

    monkeypatch.setattr(benchmark, "run_case", interrupted)
    options = BenchmarkOptions(
        shared_data / "robogyver" / "pddl", shared_data / "robogyver" / "scores", ("fs+h",)
    )
    out = tmp_path / "results.json"
    out.write_text('{"previous": true}\n', encoding="utf-8")  # what --restart would replace
    header = real_bench.real_header(options, ("sets", "pddl", "scores"), None, 1)
    scenes = find_scene_sets(shared_data / "examples")
    with pytest.raises(KeyboardInterrupt):
        real_bench.run_real_benchmark(scenes, options, 1, out, header, Console(quiet=True))
    assert out.read_text(encoding="utf-8") == '{"previous": true}\n'


def test_the_inputs_are_checked_and_grounded_once(
    shared_data: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    real_check = benchmark.check_benchmark_inputs
    checks: list[int] = []

    def counted(*args: object, **kwargs: object) -> object:
        checks.append(1)
        return real_check(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(benchmark, "check_benchmark_inputs", counted)
    monkeypatch.setattr(real_bench, "check_benchmark_inputs", counted)
    options = BenchmarkOptions(
        shared_data / "robogyver" / "pddl", shared_data / "robogyver" / "scores", ("fs+h",)
    )
    header = real_bench.real_header(options, ("sets", "pddl", "scores"), None, 1)
    scenes = find_scene_sets(shared_data / "examples")
    out = tmp_path / "results.json"
    records, _ = real_bench.run_real_benchmark(scenes, options, 1, out, header, Console(quiet=True))
    assert len(records) == len(scenes)
    assert checks == [1]  # before the progress bar, and not again inside run_benchmark
