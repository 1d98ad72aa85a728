"""Tests of ``toolsmith bench sim``: records, resume, jobs 1 vs 2, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from toolsmith.executive.behaviours.base import Robustness
from toolsmith.executive.cli.main import main
from toolsmith.executive.lab.bench_sim import executive_settings, list_scenes, without_wall_clock
from toolsmith.planner.benchmark import CONFIGS
from toolsmith.worlds.scenario import builtin_scenarios

_SCENES = {
    "tiny-hit-00": ["metal_square", "wood_long_endPoint", "yellow_foam"],
    "tiny-hit-01": ["metal_square", "wood_long_endPoint"],
}


def _tiny_suite(folder: Path) -> Path:
    """A suite folder of two small hit scenes from the built-in scenario."""
    folder.mkdir()
    base = json.loads(builtin_scenarios()["woodworking-hit-nail"].read_text())
    entries = []
    for name, keep in _SCENES.items():
        data = {**base, "name": name, "objects": [o for o in base["objects"] if o["name"] in keep]}
        (folder / f"{name}.json").write_text(json.dumps(data))
        entries.append(
            {
                "scenario": name,
                "tool": "hit",
                "file": f"{name}.json",
                "accepted": True,
                "truth": base["truth"],
            }
        )
    entries.append({"scenario": "tiny-hit-02", "tool": "hit", "file": "x.json", "accepted": False})
    manifest = {"suite": "tiny", "scenes": entries}
    (folder / "manifest.json").write_text(json.dumps(manifest))
    return folder


@pytest.fixture(scope="module")
def tiny_suite(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _tiny_suite(tmp_path_factory.mktemp("suite") / "tiny")


def _bench(suite: Path, models: Path, out: Path, *extra: str) -> int:
    argv = ["bench", "sim", "--suite", str(suite), "--models", str(models), "--out", str(out)]
    return main([*argv, *extra])


def test_the_truth_of_the_builtin_scenario_is_the_pair_the_tiny_scenes_keep() -> None:
    truth = json.loads(builtin_scenarios()["woodworking-hit-nail"].read_text())["truth"]
    assert [truth["action_part"], truth["handle"]] == _SCENES["tiny-hit-01"]


def test_list_scenes_keeps_the_accepted_scenes_in_manifest_order(tiny_suite: Path) -> None:
    listing = list_scenes(tiny_suite)
    assert listing.suite == "tiny"
    assert [s.name for s in listing.scenes] == ["tiny-hit-00", "tiny-hit-01"]
    assert listing.scenes[0].truth == ("metal_square", "wood_long_endPoint")


@pytest.mark.parametrize("name", ["fs+h", "h", "fs", "ucs", "wastar+ff", "ehc+ff"])
def test_the_executive_searches_as_the_planner_benchmark_config(name: str) -> None:
    search = executive_settings(name, 3).search
    base = CONFIGS[name]
    assert (search.search, search.heuristic, search.weight, search.use_phi) == (
        base.search, base.heuristic, base.weight, base.use_phi)  # fmt: skip


def test_bench_sim_records_resume_and_jobs_agree(
    tiny_suite: Path, fast_models: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out1 = tmp_path / "jobs1.json"
    assert _bench(tiny_suite, fast_models, out1, "--config", "fs+h,ucs", "--budget", "3") == 0
    stdout = capsys.readouterr().out
    assert "bench sim" in stdout and "fs+h" in stdout and "ucs" in stdout
    data = json.loads(out1.read_text())
    assert data["complete"] is True and data["options"]["suite"] == "tiny"
    cases = data["cases"]
    assert [(c["config"], c["case"]) for c in cases] == [
        ("fs+h", "tiny-hit-00"), ("fs+h", "tiny-hit-01"),
        ("ucs", "tiny-hit-00"), ("ucs", "tiny-hit-01")]  # fmt: skip
    for case in cases:
        assert case["tool"] == "hit" and case["domain"] == "woodworking"
        assert case["success"] is True and case["status"] == "success"
        assert case["tool_built"] == "hit"
        assert case["failed_attempts"] == len(case["attempts"]) - 1
        assert case["attempts"][-1]["outcome"] == "success"
        last = case["attempts"][-1]
        assert (last["action_part"], last["handle"]) == ("metal_square", "wood_long_endPoint")
        assert case["nodes_expanded"] >= sum(a["nodes_expanded"] for a in case["attempts"]) > 0
        assert case["plan_length"] >= 2 and case["wall_s"] > 0 and case["sim_s"] > 0
    fsh = [c for c in cases if c["config"] == "fs+h"]
    ucs = [c for c in cases if c["config"] == "ucs"]
    assert all(c["trusted_success"] and c["attempts"][0]["phi"] is not None for c in fsh)
    # Without the feature score there is no phi and nothing is trusted.
    assert all(a["phi"] is None for c in ucs for a in c["attempts"])
    # Only one construction is possible in the two-object scene.
    assert fsh[1]["failed_attempts"] == 0

    # Resume: a partial file with only the first case -> only the three others run.
    out2 = tmp_path / "jobs2.json"
    out2.write_text(json.dumps({**data, "complete": False, "cases": cases[:1]}))
    assert _bench(tiny_suite, fast_models, out2, "--config", "fs+h,ucs", "--budget", "3",
                  "--jobs", "2") == 0  # fmt: skip
    assert "1 cases done, 3 to run" in " ".join(capsys.readouterr().err.split())
    resumed = json.loads(out2.read_text())
    assert resumed["complete"] is True
    assert resumed["run"]["cases"] == 3 and resumed["run"]["seconds"] > 0
    assert resumed["cases"][0] == cases[0]  # kept as it was, not rerun
    assert [without_wall_clock(c) for c in resumed["cases"]] == [
        without_wall_clock(c) for c in cases
    ]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--per-tool", "0"], "--per-tool must be >= 1, got 0"),
        (["--config", "fs+h,nope"], "unknown config 'nope' (known: fs+h, h, fs"),
    ],
)
def test_bad_options_exit_2_with_a_message(
    extra: list[str],
    message: str,
    tiny_suite: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert _bench(tiny_suite, tmp_path, tmp_path / "r.json", *extra) == 2
    assert message in " ".join(capsys.readouterr().err.split())


@pytest.mark.parametrize("option", ["--jobs", "--budget"])
def test_jobs_and_budget_below_one_are_usage_errors(
    option: str, tiny_suite: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exit_info:
        _bench(tiny_suite, tmp_path, tmp_path / "r.json", option, "0")
    assert exit_info.value.code == 2
    assert "expected a whole number >= 1, got 0" in capsys.readouterr().err


def test_a_folder_without_manifest_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert _bench(tmp_path, tmp_path, tmp_path / "r.json") == 2
    assert "no manifest.json (build one with `toolsmith suite build`)" in capsys.readouterr().err


def test_missing_models_exit_2(
    tiny_suite: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert _bench(tiny_suite, tmp_path / "none", tmp_path / "r.json") == 2
    assert "toolsmith train --out" in capsys.readouterr().err


def test_resuming_a_file_without_identity_or_not_json_exits_2(
    tiny_suite: Path, fast_models: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "r.json"
    out.write_text(json.dumps({"options": {"suite": "tiny", "configs": ["ucs"], "budget": None},
                               "cases": []}))  # fmt: skip
    assert _bench(tiny_suite, fast_models, out, "--config", "fs+h") == 2
    err = capsys.readouterr().err
    assert "was written by an older toolsmith" in err and "give --restart" in err
    out.write_text("{not json")
    assert _bench(tiny_suite, fast_models, out) == 2
    assert "cannot resume, not a results file" in capsys.readouterr().err


def test_no_escalate_keeps_trust_and_is_part_of_what_a_resume_must_match(
    tiny_suite: Path, fast_models: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert executive_settings("fs+h", None).escalate
    assert not executive_settings("fs+h", None, escalate=False).escalate
    out = tmp_path / "trusted.json"
    assert _bench(tiny_suite, fast_models, out, "--no-escalate", "--budget", "3") == 0
    data = json.loads(out.read_text())
    assert data["options"]["escalate"] is False and data["complete"] is True
    assert all(a["trust"] for case in data["cases"] for a in case["attempts"])
    capsys.readouterr()
    assert _bench(tiny_suite, fast_models, out, "--budget", "3") == 2
    assert "belongs to a run with escalate False, not True" in capsys.readouterr().err


def test_per_tool_keeps_the_first_scenes_of_each_tool(tmp_path: Path) -> None:
    from toolsmith.executive.lab.bench_sim import SuiteListing, SuiteScene, first_per_tool

    scenes = tuple(
        SuiteScene(f"s-{tool}-{i}", tool, tmp_path / "x.json", None)
        for tool in ("hit", "flip")
        for i in range(3)
    )
    kept = first_per_tool(SuiteListing("s", tmp_path, scenes), 2)
    assert [s.name for s in kept.scenes] == ["s-hit-0", "s-hit-1", "s-flip-0", "s-flip-1"]


def test_the_recoveries_and_the_told_positions_jitter_reach_the_settings(
    capsys: pytest.CaptureFixture[str],
) -> None:
    default = executive_settings("fs+h", None)
    assert (default.recoveries, default.prior_jitter_m) == (2, 0.02)
    strict = executive_settings("fs+h", None, robustness=Robustness(0, 0.0, moves=False))
    assert (strict.recoveries, strict.prior_jitter_m, strict.recovery_moves) == (0, 0.0, False)
    assert default.recovery_moves
    for bad in ("0.08", "-0.01", "far"):
        with pytest.raises(SystemExit) as stop:
            main(["bench", "sim", "--suite", "x", "--out", "y.json", "--prior-jitter", bad])
        assert stop.value.code == 2
        assert "--prior-jitter: expected metres in [0, 0.08)" in capsys.readouterr().err
