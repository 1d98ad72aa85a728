"""``toolsmith bench sets`` and ``toolsmith bench real`` end to end on the recorded data."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from toolsmith.executive.cli.main import main


def test_bench_real_on_the_example_manifests(
    shared_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "results.json"
    argv = [
        "bench", "real", "--sets", str(shared_data / "examples"),
        "--pddl", str(shared_data / "robogyver" / "pddl"),
        "--scores", str(shared_data / "robogyver" / "scores"),
        "--config", "fs+h,h", "--budget", "20", "--out", str(out),
    ]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "Table 1" in printed and "Table 3" in printed
    results = json.loads(out.read_text())
    assert results["complete"] is True
    assert {(c["config"], c["case"]) for c in results["cases"]} == {
        (config, case) for config in ("fs+h", "h") for case in ("flip_example", "squeegee_example")
    }
    for case in results["cases"]:
        assert {"tool", "case", "config", "success", "failed_attempts", "nodes_expanded",
                "plan_length", "search_seconds", "attempts"} <= set(case)  # fmt: skip
        for attempt in case["attempts"]:
            assert {"action_part", "handle", "trust", "nodes_expanded", "seconds"} <= set(attempt)
    assert results["summary"]["configs"]["fs+h"]["success"] == 2


def test_bench_sets_then_bad_config(
    shared_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sets = tmp_path / "sets"
    scores = str(shared_data / "robogyver" / "scores")
    assert main(["bench", "sets", "--scores", scores, "--out", str(sets), "--per-tool", "1"]) == 0
    assert len(list(sets.rglob("*.json"))) == 6
    argv = ["bench", "real", "--sets", str(sets), "--pddl", str(tmp_path), "--scores", scores,
            "--config", "fs+h,best", "--out", str(tmp_path / "r.json")]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown config 'best'" in err[0]


def test_backend_ray_without_ray_says_how_to_install_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    argv = ["bench", "sim", "--suite", str(tmp_path), "--backend", "ray", "--out", "r.json"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.strip() == (
        "toolsmith: error: --backend ray needs ray, an optional extra: "
        "pip install 'toolsmith[ray]' (or use --backend local)"
    )
