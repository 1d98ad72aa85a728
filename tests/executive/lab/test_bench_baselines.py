"""Tests of ``bench sim``'s baselines and seeds: copies as cases, rankings, honest metrics."""

from __future__ import annotations

import json
import shutil
import zlib
from pathlib import Path

import pytest

from toolsmith.executive.cli.main import main
from toolsmith.executive.lab.bench_sim import list_scenes, memo_table
from toolsmith.executive.lab.sim_metrics import ATTEMPT_CAUSES, PAIRED_VALUES
from toolsmith.worlds.scenario import builtin_scenarios

KEEP = ["metal_square", "wood_long_endPoint", "yellow_foam", "screwdriver_small"]


def _suite(folder: Path, name: str = "tiny") -> Path:
    """A suite of one hit scene with two copies; metal_square on wood_long_endPoint works."""
    folder.mkdir(parents=True)
    base = json.loads(builtin_scenarios()["woodworking-hit-nail"].read_text())
    data = {**base, "name": f"{name}-hit-00", "objects": [o for o in base["objects"]
                                                           if o["name"] in KEEP]}  # fmt: skip
    del data["truth"]
    data["seed"] += zlib.crc32(name.encode()) % 1000  # another suite draws another world
    (folder / f"{name}-hit-00.json").write_text(json.dumps(data))
    copies = []
    for k in range(2):
        moved = [{**o, "x": round(o["x"] + 0.004 * k, 4)} for o in data["objects"]]
        copy = {
            **data,
            "name": f"{name}-hit-00-copy{k}",
            "seed": data["seed"] + k,
            "objects": moved,
        }
        copies.append(f"{name}-hit-00.copy{k}.json")
        (folder / copies[-1]).write_text(json.dumps(copy))
    working = {"tool": "hit", "action_part": "metal_square", "handle": "wood_long_endPoint",
               "success_rate": 1.0}  # fmt: skip
    entry = {"scenario": f"{name}-hit-00", "tool": "hit", "file": f"{name}-hit-00.json",
             "accepted": True, "objects": [{"name": n, "family": "catalogue"} for n in KEEP],
             "working_pairs": [working], "copies": copies}  # fmt: skip
    (folder / "manifest.json").write_text(json.dumps({"suite": name, "scenes": [entry]}))
    return folder


def _bench(suite: Path, models: Path, out: Path, *extra: str) -> int:
    argv = ["bench", "sim", "--suite", str(suite), "--models", str(models), "--out", str(out)]
    return main([*argv, *extra])


def test_seeds_run_every_scene_as_its_copies(tmp_path: Path) -> None:
    suite = _suite(tmp_path / "s")
    listing = list_scenes(suite, seeds=2)
    assert [s.name for s in listing.scenes] == ["tiny-hit-00-copy0", "tiny-hit-00-copy1"]
    assert {s.scene for s in listing.scenes} == {"tiny-hit-00"}
    assert listing.scenes[1].working == (("hit", "metal_square", "wood_long_endPoint", 1.0),)
    with pytest.raises(Exception, match="copies: 2, fewer than --seeds 3"):
        list_scenes(suite, seeds=3)


def test_oracle_and_random_run_beside_fgs_with_intervals_in_the_summary(
    tmp_path: Path, fast_models: Path
) -> None:
    out = tmp_path / "r.json"
    suite = _suite(tmp_path / "s")
    configs = "fs+h,oracle,random,shape,material"
    assert (
        _bench(suite, fast_models, out, "--config", configs, "--seeds", "2", "--budget", "4") == 0
    )
    results = json.loads(out.read_text())
    assert len(results["cases"]) == 10 and results["complete"] is True
    oracle = [c for c in results["cases"] if c["config"] == "oracle"]
    for case in oracle:  # the working pair first: no failed attempt
        assert case["attempts"][0]["action_part"] == "metal_square"
        assert case["success"] and case["failed_attempts"] == 0
    summary = results["summary"]
    assert set(summary) == set(configs.split(","))
    assert summary["oracle"]["failed_attempts"] == {"mean": 0.0, "ci95": [0.0, 0.0]}
    # the hand-made suite records no parameters: the results say so
    assert results["options"]["suite_parameters"] == {"recorded": False, "differences": []}
    for name, metrics in summary.items():
        assert metrics["cases"] == 2 and metrics["scenes"] == 1
        if name != "random":  # each config beside random, on the same cases
            assert set(metrics["vs_random"]) == set(PAIRED_VALUES)
        assert set(metrics["causes"]) == set(ATTEMPT_CAUSES)
        assert metrics["run_budget"] == 4  # the run's cap, beside the target's budget of 10
        assert metrics["budget"] == 10 and metrics["censored"] <= metrics["cases"]


def test_memo_counts_another_suites_working_pairs_and_needs_one(
    tmp_path: Path, fast_models: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other = _suite(tmp_path / "other", "other")
    suite = _suite(tmp_path / "s")
    assert memo_table(other, suite) == (
        (("hit", "", "wood_long_endPoint"), 1.0),
        (("hit", "metal_square", ""), 1.0),
        (("hit", "metal_square", "wood_long_endPoint"), 1.0),
    )
    assert _bench(suite, fast_models, tmp_path / "m.json", "--config", "memo", "--seeds", "2") == 2
    assert "--config memo needs --memo-from DIR" in capsys.readouterr().err
    assert _bench(suite, fast_models, tmp_path / "m.json", "--config", "memo", "--seeds", "2",
                  "--memo-from", str(suite)) == 2  # fmt: skip
    assert "holds the scenes of" in capsys.readouterr().err
    # A renamed copy holds the same worlds: refused. Scenes of the same names but other worlds
    # (the rebuilt paper-sim beside the retired one) are another suite.
    renamed = Path(shutil.copytree(suite, tmp_path / "renamed"))
    manifest = json.loads((renamed / "manifest.json").read_text())
    manifest["suite"], manifest["scenes"][0]["scenario"] = "renamed", "renamed-hit-00"
    (renamed / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(Exception, match="holds the scenes of"):
        memo_table(renamed, suite)
    same_names = Path(shutil.copytree(suite, tmp_path / "same-names"))
    for path in same_names.glob("tiny-hit-00*.json"):
        scene = json.loads(path.read_text())
        path.write_text(json.dumps({**scene, "seed": scene["seed"] + 100}))
    assert memo_table(same_names, suite)
    empty = _suite(tmp_path / "empty", "empty")
    manifest = json.loads((empty / "manifest.json").read_text())
    manifest["scenes"][0]["working_pairs"] = []
    (empty / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(Exception, match="no working pair in any scene to memorise"):
        memo_table(empty, suite)
    results = tmp_path / "memo.json"
    assert _bench(suite, fast_models, results, "--config", "memo", "--seeds", "1",
                  "--memo-from", str(other), "--budget", "3") == 0  # fmt: skip
    document = json.loads(results.read_text())
    (case,) = document["cases"]
    first = case["attempts"][0]  # the pair the other suite's scene worked with comes first
    assert (first["action_part"], first["handle"]) == ("metal_square", "wood_long_endPoint")
    assert document["options"]["memo_from"] == str(other)
    assert document["identity"]["options"]["memo_from"] == "other"
    assert _bench(suite, fast_models, tmp_path / "m.json", "--config", "best") == 2
    assert "unknown config 'best'" in capsys.readouterr().err


def test_a_retired_suites_designated_pair_is_the_oracles_working_pair() -> None:
    from toolsmith.worlds.scenario import DATA

    listing = list_scenes(DATA / "suites" / "retired" / "paper-sim", seeds=3)
    first = listing.scenes[0]
    assert first.name == "paper-sim-hit-00" and first.base == ""  # no copies: run once
    assert first.working == (("hit", "metal_square", "wood_long_endPoint", 1.0),)
