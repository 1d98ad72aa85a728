"""Tests of what a results file belongs to and of ``bench sim``'s resume that checks it."""

from __future__ import annotations

import dataclasses
import json
import subprocess
from pathlib import Path

import pytest

import toolsmith
from toolsmith.executive.cli.main import main
from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab import results_identity
from toolsmith.executive.lab.bench_sim import list_scenes
from toolsmith.executive.lab.results_identity import (
    CodeVersion,
    InputIdentity,
    RunIdentity,
    code_version,
    json_sha256,
    resume_cases,
)
from toolsmith.executive.lab.sim_sweep import SimSweep
from toolsmith.worlds.scenario import builtin_scenarios

ROOT = Path(__file__).resolve().parents[3]
SAMPLE = ROOT / "benchmarks" / "results" / "sim_bench_sample.json"
_KEEP = ["metal_square", "wood_long_endPoint"]
"""The two objects of every tiny scene: one construction, found at once."""


def _suite(folder: Path, names: list[str], suite: str = "tiny") -> Path:
    """A suite folder of two-object hit scenes named ``names``, its manifest naming ``suite``."""
    folder.mkdir(parents=True)
    base = json.loads(builtin_scenarios()["woodworking-hit-nail"].read_text())
    entries = []
    for name in names:
        data = {**base, "name": name, "objects": [o for o in base["objects"] if o["name"] in _KEEP]}
        (folder / f"{name}.json").write_text(json.dumps(data))
        entries.append({"scenario": name, "tool": "hit", "file": f"{name}.json",
                        "accepted": True, "truth": base["truth"]})  # fmt: skip
    (folder / "manifest.json").write_text(
        json.dumps({"suite": suite, "seed": 0, "scenes": entries})
    )
    return folder


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _suite(tmp_path_factory.mktemp("a") / "tiny", ["tiny-hit-00", "tiny-hit-01"])


def _sweep(suite: Path, models: Path, out: Path) -> SimSweep:
    """The sweep ``bench sim --config fs+h --budget 3 --no-escalate`` runs."""
    return SimSweep(
        list_scenes(suite), ("fs+h",), models, out, 3, False, "local", 1, None, seeds=3
    )  # the CLI's default


def _case(name: str, **changes: object) -> dict[str, object]:
    """A valid stored fs+h case named ``name`` (a recorded one, renamed)."""
    raw = json.loads(SAMPLE.read_text())["cases"][0]
    return {**raw, "case": name, "config": "fs+h", **changes}


def _write(suite: Path, models: Path, out: Path, cases: list[dict[str, object]]) -> bytes:
    """Write a partial results file of ``suite``'s run holding ``cases``; return its bytes."""
    sweep = _sweep(suite, models, out)
    header = sweep.header(sweep.identity())
    out.write_text(json.dumps({**header, "complete": False, "cases": cases}))
    return out.read_bytes()


def _bench(suite: Path, models: Path, out: Path, *extra: str) -> int:
    argv = ["bench", "sim", "--suite", str(suite), "--models", str(models), "--out", str(out),
            "--config", "fs+h", "--budget", "3", "--no-escalate", *extra]  # fmt: skip
    return main(argv)


def _one_error_line(capsys: pytest.CaptureFixture[str]) -> str:
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    lines = [line for line in lines if not line.startswith("pybullet build time")]
    assert len(lines) == 1, lines
    assert lines[0].startswith("toolsmith: error: ")
    return lines[0]


def test_resuming_another_suites_file_is_refused_and_restart_starts_over(
    tiny: Path, fast_models: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # The same suite name, another folder: a case the 2-scene suite does not have.
    other = _suite(tmp_path / "other" / "tiny", ["tiny-hit-00", "tiny-hit-05", "tiny-hit-06"])
    out = tmp_path / "out.json"
    before = _write(other, fast_models, out, [_case("tiny-hit-05")])
    assert _bench(tiny, fast_models, out) == 2
    line = _one_error_line(capsys)
    assert f"--out {out} belongs to suite tiny ({other}, sha256 " in line
    assert "3 scenes), not to suite tiny (" in line and "2 scenes); give --restart" in line
    assert out.read_bytes() == before  # refused before anything ran or was written

    assert _bench(tiny, fast_models, out, "--restart", "--per-tool", "1") == 0
    data = json.loads(out.read_text())
    assert data["complete"] is True
    assert [c["case"] for c in data["cases"]] == ["tiny-hit-00"]
    assert data["cases"][0]["success"] is True
    assert data["identity"]["inputs"][0]["count"] == 1
    capsys.readouterr()
    assert _bench(tiny, fast_models, out, "--per-tool", "1") == 0  # the new file resumes
    assert "1 cases done, 0 to run" in " ".join(capsys.readouterr().err.split())
    assert _bench(tiny, fast_models, out) == 2  # all the scenes is another run
    assert "belongs to a run with per_tool 1, not none" in _one_error_line(capsys)


def test_a_stored_case_without_success_is_refused_naming_file_index_and_field(
    tiny: Path, fast_models: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out.json"
    broken = {k: v for k, v in _case("tiny-hit-01").items() if k != "success"}
    before = _write(tiny, fast_models, out, [_case("tiny-hit-00"), broken])
    assert _bench(tiny, fast_models, out) == 2
    line = _one_error_line(capsys)
    assert f"{out}: cases[1]: missing field 'success'" in line and "--restart" in line
    assert out.read_bytes() == before


def test_a_same_run_resume_keeps_the_done_cases_and_runs_only_the_rest(
    tiny: Path, fast_models: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out.json"
    done = _case("tiny-hit-00", wall_s=123.456)  # a marker a rerun would not reproduce
    _write(tiny, fast_models, out, [done])
    assert _bench(tiny, fast_models, out) == 0
    assert "1 cases done, 1 to run" in " ".join(capsys.readouterr().err.split())
    data = json.loads(out.read_text())
    assert data["complete"] is True and data["run"]["cases"] == 1
    assert data["cases"][0] == done
    assert data["cases"][1]["case"] == "tiny-hit-01" and data["cases"][1]["success"] is True


@pytest.mark.parametrize(
    ("cases", "message"),
    [
        ([_case("tiny-hit-09")], "cases[0]: case 'tiny-hit-09' under config 'fs+h' is not in"),
        (
            [_case("tiny-hit-00"), _case("tiny-hit-00")],
            "cases[1]: case 'tiny-hit-00' under config 'fs+h' is again not in this run",
        ),
        ([_case("tiny-hit-00", config="ucs")], "under config 'ucs' is not in this run"),
        (
            [_case("tiny-hit-00", wall_s=float("nan"))],
            "cases[0]: field 'wall_s': expected a finite number",
        ),
        (
            [{k: v for k, v in _case("tiny-hit-00").items() if k != "seed"}],
            "cases[0]: missing field 'seed'",
        ),
    ],
)
def test_stored_cases_that_are_not_the_runs_are_refused(
    cases: list[dict[str, object]],
    message: str,
    tiny: Path,
    fast_models: Path,
    tmp_path: Path,
) -> None:
    out = tmp_path / "out.json"
    _write(tiny, fast_models, out, cases)
    sweep = _sweep(tiny, fast_models, out)
    pairs = [(s.name, "fs+h") for s in sweep.listing.scenes]
    with pytest.raises(ExecutiveError, match="give --restart to start over") as refused:
        resume_cases(out, sweep.identity(), pairs, simulated=True)
    assert message in str(refused.value)


def test_a_changed_scene_file_or_options_or_code_is_another_run(
    tiny: Path, fast_models: Path, tmp_path: Path
) -> None:
    copy = _suite(tmp_path / "copy" / "tiny", ["tiny-hit-00", "tiny-hit-01"])
    original = _sweep(tiny, fast_models, tmp_path / "o.json").identity()
    moved = _sweep(copy, fast_models, tmp_path / "o.json").identity()
    assert original.difference(moved) is None  # the same content elsewhere is the same suite
    scene = copy / "tiny-hit-01.json"
    scene.write_text(scene.read_text().replace('"seed"', '"seed" ', 1) + " ")
    assert original.difference(_sweep(copy, fast_models, tmp_path / "o.json").identity()) is None
    data = json.loads(scene.read_text())
    scene.write_text(json.dumps({**data, "seed": data["seed"] + 1}))
    changed = _sweep(copy, fast_models, tmp_path / "o.json").identity()
    assert original.difference(changed) is not None
    assert "belongs to suite tiny" in str(original.difference(changed))
    budget = dataclasses.replace(original, options=(("configs", ("fs+h",)), ("budget", 5)))
    assert original.difference(budget) == "belongs to a run with budget 3, not 5"
    code = dataclasses.replace(original, code=CodeVersion("9.9", "deadbeefcafe"))
    assert original.difference(code) == (
        f"was written by {original.code.describe()}, not by this toolsmith 9.9 (commit deadbeef)"
    )
    real = dataclasses.replace(original, command="bench real")
    assert original.difference(real) == "holds a bench sim run, not bench real"


def test_the_identity_block_reads_back_and_bad_blocks_are_named(
    tiny: Path, fast_models: Path, tmp_path: Path
) -> None:
    identity = _sweep(tiny, fast_models, tmp_path / "o.json").identity()
    stored = json.loads(json.dumps(identity.to_json()))
    assert RunIdentity.from_json(stored, "here") == identity
    assert stored["code"]["version"] == toolsmith.__version__
    assert [i["role"] for i in stored["inputs"]] == ["suite", "models"]
    with pytest.raises(ExecutiveError, match=r"here: format: expected 'toolsmith-results-identi"):
        RunIdentity.from_json({**stored, "format": "x"}, "here")
    bad = {**stored, "inputs": [{**stored["inputs"][0], "count": "2"}]}
    with pytest.raises(ExecutiveError, match=r"here: inputs\[0\]: count: expected an integer"):
        RunIdentity.from_json(bad, "here")
    with pytest.raises(ValueError, match="role: expected one of suite"):
        InputIdentity("disk", "x", "x", "0" * 64, 1)


def test_resume_cases_of_no_file_is_nothing_and_other_files_are_refused(
    tiny: Path, fast_models: Path, tmp_path: Path
) -> None:
    identity = _sweep(tiny, fast_models, tmp_path / "o.json").identity()
    assert resume_cases(tmp_path / "none.json", identity, [], simulated=True) == ()
    out = tmp_path / "r.json"
    for text, message in (
        ("[1, 2]", "cannot resume, not a results file (expected an object with 'cases')"),
        ('{"cases": []}', "was written by an older toolsmith"),
        ("{", "cannot resume, not a results file (line 1 column 2"),
    ):
        out.write_text(text)
        with pytest.raises(ExecutiveError, match="give --restart to start over") as refused:
            resume_cases(out, identity, [], simulated=True)
        assert message in str(refused.value)


def test_json_content_hash_ignores_layout_but_not_content(tmp_path: Path) -> None:
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text('{"x": 1, "y": [1, 2]}')
    b.write_text('\ufeff{\n "y": [1, 2],\n "x": 1\n}\n', encoding="utf-8")
    assert json_sha256(a) == json_sha256(b)
    b.write_text('{"x": 2, "y": [1, 2]}')
    assert json_sha256(a) != json_sha256(b)


def test_the_code_version_needs_no_git(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert code_version().version == toolsmith.__version__
    assert results_identity._git_commit(tmp_path) is None  # not a checkout
    (tmp_path / ".git").mkdir()

    def no_git(*args: object, **kwargs: object) -> None:
        raise FileNotFoundError("git")

    monkeypatch.setattr(subprocess, "run", no_git)
    assert results_identity._git_commit(tmp_path) is None


def test_uncommitted_edits_give_another_code_version(tmp_path: Path) -> None:
    def git(*command: str) -> None:
        subprocess.run(["git", "-C", str(tmp_path), *command], check=True, capture_output=True)

    code = tmp_path / "planner" / "a.py"
    code.parent.mkdir()
    code.write_text("x = 1\n")
    (tmp_path / "results.json").write_text("{}\n")
    git("init", "-q")
    git("add", "planner/a.py", "results.json")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "a")
    clean = results_identity._git_commit(tmp_path)
    assert clean is not None and len(clean) == 40
    (tmp_path / "results.json").write_bytes(b"{} \xe9\n")  # a results file is not code
    assert results_identity._git_commit(tmp_path) == clean
    code.write_bytes(b"x = 2  # caf\xe9\n")  # not UTF-8: hashed as bytes
    edited = results_identity._git_commit(tmp_path)
    assert edited is not None and edited.startswith(clean + "+dirty.")
    assert results_identity._git_commit(tmp_path) == edited  # the same edits, the same version
    code.write_text("x = 3\n")
    assert results_identity._git_commit(tmp_path) not in (clean, edited)
    described = results_identity.CodeVersion("0.1.0", edited).describe()
    edits = edited[-12:]
    assert described == f"toolsmith 0.1.0 (commit {clean[:8]} with uncommitted edits {edits})"
    code.write_text("x = 1\n")
    assert results_identity._git_commit(tmp_path) == clean
    (tmp_path / "planner" / "new.py").write_text("y = 1\n")  # a module git does not track yet
    added = results_identity._git_commit(tmp_path)
    assert added is not None and added.startswith(clean + "+dirty.")
    (tmp_path / "planner" / "new.py").write_text("y = 2\n")
    assert results_identity._git_commit(tmp_path) not in (clean, added)
