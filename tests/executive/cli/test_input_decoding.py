"""Command-line tests: a non-UTF-8 byte, an implausible cloud or a time limit is one line, no
traceback: exit 2 for bad input (the file and byte offset named), 1 for a timeout."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from toolsmith.executive.cli.main import main
from toolsmith.perception.io.ply import write_ply
from toolsmith.worlds.scenario import SCENARIO_DIR

SUITES = SCENARIO_DIR.parent / "suites"


def _one_line_error(capsys: pytest.CaptureFixture[str], code: int, pattern: str) -> str:
    out, err = capsys.readouterr()
    assert code == 2, err
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    assert err.startswith("toolsmith: error: ")
    assert re.search(pattern, err), err
    return out


def _bad_scenario(tmp_path: Path) -> tuple[Path, int]:
    data = (SCENARIO_DIR / "cooking-flip-eggs.json").read_bytes()
    at = data.index(b"cooking")
    path = tmp_path / "eggs.json"
    path.write_bytes(data[:at] + b"\xff" + data[at:])
    return path, at


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "{scenario}"],
        ["tree", "{scenario}"],
        ["try", "{scenario}", "a", "b"],
        ["snapshot", "{scenario}", "--out", "{tmp}/s.png"],
    ],
    ids=["run", "tree", "try", "snapshot"],
)
def test_a_scenario_with_a_bad_byte_is_one_line_naming_the_offset(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    path, at = _bad_scenario(tmp_path)
    args = [a.format(scenario=path, tmp=tmp_path) for a in argv]
    code = main(args)
    _one_line_error(capsys, code, rf"eggs\.json: not UTF-8 text: byte 0xff at byte offset {at} ")
    assert not (tmp_path / "s.png").exists()


def test_a_suite_manifest_with_a_bad_byte_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    shipped = next(p for p in sorted(SUITES.iterdir()) if (p / "manifest.json").is_file())
    suite = tmp_path / "suite"
    shutil.copytree(shipped, suite)
    manifest = suite / "manifest.json"
    data = manifest.read_bytes()
    at = data.index(b"scenes")
    manifest.write_bytes(data[:at] + b"\xfe" + data[at:])
    code = main(["suite", "verify", str(suite), "--out", str(tmp_path / "v.json")])
    _one_line_error(capsys, code, rf"manifest\.json: not UTF-8 text: byte 0xfe at byte offset {at}")


def test_a_results_file_with_a_bad_byte_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "results.json"
    path.write_bytes(b'{"cases": [\x80]}')
    code = main(["report", str(path), "--out", str(tmp_path / "r.md")])
    _one_line_error(capsys, code, r"results\.json: not UTF-8 text: byte 0x80 at byte offset 11")


def test_a_pddl_file_with_a_bad_byte_is_one_line(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    real_task_files: dict[str, tuple[Path, Path]],
) -> None:
    domain, problem = real_task_files["flip"]
    data = problem.read_bytes()
    at = data.index(b"(:init")
    bad = tmp_path / "task01.pddl"
    bad.write_bytes(data[:at] + b"\xe9" + data[at:])
    code = main(["plan", str(domain), str(bad)])
    _one_line_error(capsys, code, rf"task01\.pddl: not UTF-8 text: byte 0xe9 at byte offset {at}")


def test_a_pddl_file_with_a_byte_order_mark_plans(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    real_task_files: dict[str, tuple[Path, Path]],
) -> None:
    domain, problem = real_task_files["flip"]
    bom = tmp_path / "task01.pddl"
    bom.write_bytes(b"\xef\xbb\xbf" + problem.read_bytes())
    assert main(["plan", str(domain), str(bom)]) == 0
    assert capsys.readouterr().out.startswith("plan: ")


def test_a_score_table_with_a_bad_value_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], real_scores: Path
) -> None:
    scores = tmp_path / "scores"
    shutil.copytree(real_scores, scores)
    lines = (scores / "pierce.csv").read_text(encoding="utf-8").splitlines()
    lines[1] = lines[1].split(",")[0] + ",nan"
    (scores / "pierce.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    code = main(["plan", "--scores", str(scores)])
    _one_line_error(capsys, code, r"pierce\.csv:2: pierce: expected 0 or 1, got 'nan'")


def test_a_huge_cloud_is_one_line_naming_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], shared_data: Path
) -> None:
    clouds = tmp_path / "clouds"
    clouds.mkdir()
    points = np.random.default_rng(0).uniform(0.0, 0.1, (100, 3)) + np.array([0.0, 0.0, 1.2])
    write_ply(clouds / "good.ply", points)
    write_ply(clouds / "scan_mm.ply", points * 1000.0)
    code = main(["features", "--clouds", str(clouds), "--out", str(tmp_path / "esf.csv")])
    _one_line_error(
        capsys,
        code,
        r"scan_mm\.ply: a coordinate of 1\d{3}(\.\d+)? m; expected an object scan in metres",
    )
    assert not (tmp_path / "esf.csv").exists()


def test_a_cloud_with_too_few_points_is_one_line_naming_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    clouds = tmp_path / "clouds"
    clouds.mkdir()
    write_ply(clouds / "scan.ply", np.array([[0, 0, 1.2], [0.01, 0, 1.2], [0, 0.01, 1.2]] * 5))
    code = main(["features", "--clouds", str(clouds), "--out", str(tmp_path / "esf.csv")])
    _one_line_error(capsys, code, r"scan\.ply: 3 distinct points; need at least 10$")


def test_plan_time_limit_covers_grounding(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    real_task_files: dict[str, tuple[Path, Path]],
) -> None:
    domain, problem = real_task_files["flip"]
    extra = " ".join(f"extra{i}" for i in range(1000))
    text = problem.read_text(encoding="utf-8").replace("obj0 obj1", f"{extra} obj0 obj1", 1)
    big = tmp_path / "big.pddl"
    big.write_text(text, encoding="utf-8")
    assert main(["plan", str(domain), str(big), "--time-limit", "2", "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["status"] == "timeout"
    assert report["plan"] is None and report["expanded"] == 0
    assert report["stopped"]["stage"] == "grounding"
    assert report["message"].startswith("ran out of time while grounding")
    assert main(["plan", str(domain), str(big), "--time-limit", "2"]) == 1
    out, err = capsys.readouterr()
    assert out.startswith("no plan (timeout): ran out of time while grounding (")
    assert len(out.splitlines()) == 1 and err == ""


@pytest.mark.parametrize("command", ["tree", "report", "replay"])
def test_json_nested_deeper_than_python_reads_is_one_line(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / ("deep.jsonl" if command == "replay" else "deep.json")
    deep = "[" * 100_000 + "]" * 100_000
    path.write_text(deep + "\n" + ('{"event": "x"}\n' if command == "replay" else ""))
    argv = [command, str(path)] + (["--out", str(tmp_path / "r.md")] if command == "report" else [])
    _one_line_error(capsys, main(argv), r"deep\.json.*: .*nested too deeply")


def test_bench_real_time_limit_covers_grounding_before_any_case(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], shared_data: Path
) -> None:
    import shutil

    pddl = Path(shutil.copytree(shared_data / "robogyver" / "pddl", tmp_path / "pddl"))
    problem = pddl / "cooking" / "flip" / "task01.pddl"
    extra = " ".join(f"extra{i}" for i in range(1000))
    problem.write_text(
        problem.read_text(encoding="utf-8").replace("obj0 obj1", f"{extra} obj0 obj1", 1),
        encoding="utf-8",
    )
    sets = tmp_path / "sets"
    sets.mkdir()
    shutil.copy2(shared_data / "examples" / "flip_example.json", sets / "flip.json")
    out = tmp_path / "real.json"
    scores = shared_data / "robogyver" / "scores"
    argv = ["bench", "real", "--sets", str(sets), "--pddl", str(pddl), "--scores", str(scores),
            "--time-limit", "2", "--out", str(out)]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(
        f"toolsmith: error: {problem}: ran out of time while"
    )
    assert "--time-limit bounds each task's parsing and grounding" in err[0]
    assert not out.exists()  # refused before any case
