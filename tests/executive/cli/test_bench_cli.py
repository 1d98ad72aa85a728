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


def _real(shared_data: Path, out: Path, *extra: str) -> int:
    """``bench real`` on the two example scene sets (``--budget 20``, fs+h and h unless given)."""
    argv = ["bench", "real", "--sets", str(shared_data / "examples"),
            "--pddl", str(shared_data / "robogyver" / "pddl"),
            "--scores", str(shared_data / "robogyver" / "scores"),
            "--budget", "20", "--out", str(out), *extra]  # fmt: skip
    return main(argv if "--config" in extra else [*argv, "--config", "fs+h,h"])


def _error_lines(capsys: pytest.CaptureFixture[str]) -> list[str]:
    err = capsys.readouterr().err.splitlines()
    return [line for line in err if line.strip() and not line.startswith("pybullet build")]


def test_bench_real_resumes_only_the_cases_its_file_lacks(
    shared_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "results.json"
    assert _real(shared_data, out) == 0
    full = json.loads(out.read_text())
    assert full["identity"]["command"] == "bench real"
    assert [i["count"] for i in full["identity"]["inputs"]] == [2, 4, 5]  # sets, pddl, tables
    kept = {**full["cases"][1], "search_seconds": 99.0}  # a marker a rerun would not give
    out.write_text(json.dumps({**full, "complete": False, "cases": [kept]}))
    capsys.readouterr()
    assert _real(shared_data, out) == 0
    assert "1 cases done, 3 to run" in " ".join(capsys.readouterr().err.split())
    resumed = json.loads(out.read_text())
    assert resumed["complete"] is True
    keys = [(c["config"], c["case"]) for c in resumed["cases"]]
    assert keys == [(c["config"], c["case"]) for c in full["cases"]]
    assert resumed["cases"][1] == kept
    assert resumed["summary"]["configs"]["fs+h"]["cases"] == 2


def test_bench_real_refuses_a_file_of_another_run_unless_restarted(
    shared_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "results.json"
    assert _real(shared_data, out) == 0
    before = out.read_bytes()
    capsys.readouterr()
    assert _real(shared_data, out, "--config", "fs+h") == 2
    assert _error_lines(capsys) == [
        f"toolsmith: error: --out {out} belongs to a run with configs fs+h,h, not fs+h; "
        "give --restart to start over"
    ]
    assert out.read_bytes() == before
    data = json.loads(before)
    del data["cases"][2]["success"]
    out.write_text(json.dumps(data))
    assert _real(shared_data, out) == 2
    [line] = _error_lines(capsys)
    assert f"--out: {out}: cases[2]: missing field 'success'; cannot resume" in line
    assert _real(shared_data, out, "--config", "fs+h", "--restart") == 0
    restarted = json.loads(out.read_text())
    assert restarted["complete"] is True and len(restarted["cases"]) == 2
    assert restarted["identity"]["options"]["configs"] == ["fs+h"]
