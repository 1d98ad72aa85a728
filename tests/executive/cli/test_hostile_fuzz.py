"""Fuzzing every command with hostile inputs and outputs: one line, the right code, no leftovers.

Every command that reads a file or writes one gets its own examples (``plan``, ``tree``,
``report``, ``replay``, ``snapshot``, ``try``, ``run``, ``features``, ``score``, ``train``,
``bench sets|real|sim``, ``suite build|faults|verify``), each on copies of real inputs with one
hostile change: a byte that is not UTF-8 at a random offset of an input file, a UTF-8 byte-order
mark (which must be accepted), the file cut at a random offset, the output path a folder (or a
file where a folder is meant) or under a file, or a NaN, 0.5 or -1 in a random cell of a score
table.
The command must answer without a traceback, with an exit code a clean answer has, a refusal as
exactly one line ``toolsmith: error: ...`` naming the file (the field's table for a bad cell),
and leave no temporary file in its folder. Commands whose accepted input means a long run (a
simulation, a training) draw only the changes that must be refused before any work.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from benchmarks.hostile_judge import Outcome, judge
from benchmarks.hostile_setup import BOM, TEMP_NAME, args
from tests.executive.cli.test_replay import EVENTS, write_trace
from toolsmith.executive.cli.main import main

REPO = Path(__file__).resolve().parents[3]
SCENARIO = REPO / "worlds" / "data" / "scenarios" / "cooking-flip-eggs.json"
HIT = REPO / "worlds" / "data" / "scenarios" / "woodworking-hit-nail.json"
RESULTS = REPO / "benchmarks" / "results" / "sim_bench_sample.json"
TABLES = ("shape", "material_class", "pierce", "grasp", "magnets")

NEVER_VALID = {"nan"}
"""A cell value no table accepts: not a finite number."""
COUNTS_AND_FLAGS = {"pierce", "grasp", "magnets"}
"""Tables of binary flags and counts: 0.5 and -1 are no value of theirs."""


@dataclass(frozen=True)
class Command:
    """A fast command on copies of its inputs in a folder.

    Attributes:
        template: Its arguments, ``{d}`` the folder holding the copies.
        inputs: The files the command reads, relative to the folder.
        out: Its output, relative to the folder (None: it prints only).
        out_is_folder: Whether the output is a folder.
        scored: Whether it reads the score tables (``scores/<table>.csv``).
        long: Whether an accepted input runs long (only refused changes are drawn).
    """

    template: str
    inputs: tuple[str, ...]
    out: str | None = None
    out_is_folder: bool = False
    scored: bool = False
    long: bool = False

    def argv(self, folder: Path) -> list[str]:
        """Return the arguments for the copies in ``folder``."""
        return args(self.template, d=folder)


SCORES = tuple(f"scores/{table}.csv" for table in TABLES)
SUITE = REPO / "worlds" / "data" / "suites" / "paper-sim"
SUITE_SCENE = "paper-sim-hit-00"
"""The one scene of the suite the suite commands read (cut from the shipped paper-sim)."""
COMMANDS: dict[str, Command] = {
    "plan": Command(
        "plan {d}/domain.pddl {d}/task01.pddl --scores {d}/scores --set {d}/flip_example.json "
        "--time-limit 2",
        ("domain.pddl", "task01.pddl", "flip_example.json", *SCORES),
        scored=True,
    ),
    "tree": Command(
        "tree {d}/scenario.json --out {d}/tree.txt",
        ("scenario.json",),
        out="tree.txt",
    ),
    "report": Command(
        "report {d}/results.json --out {d}/report.md",
        ("results.json",),
        out="report.md",
    ),
    "bench sets": Command(
        "bench sets --scores {d}/scores --per-tool 1 --out {d}/sets",
        SCORES,
        out="sets",
        out_is_folder=True,
        scored=True,
    ),
    "bench real": Command(
        "bench real --sets {d}/sets --pddl {d}/pddl --scores {d}/scores --budget 1 "
        "--out {d}/real.json",
        ("pddl/cooking/domain.pddl", "pddl/cooking/flip/task01.pddl", "sets/flip.json", *SCORES),
        out="real.json",
        scored=True,
    ),
    "features": Command(
        "features --clouds {d}/clouds --out {d}/esf.csv",
        ("clouds/donut.ply",),
        out="esf.csv",
    ),
    "replay": Command("replay {d}/run.jsonl", ("run.jsonl",)),
    "snapshot": Command(
        "snapshot {d}/scenario.json --out {d}/snap.png", ("scenario.json",), out="snap.png"
    ),
    "try": Command("try {d}/hit.json metal_square wood_long_endPoint", ("hit.json",), long=True),
    "run": Command(
        "run {d}/scenario.json --budget 1 --trace {d}/run-out.jsonl",
        ("scenario.json",),
        out="run-out.jsonl",
        long=True,
    ),
    "score": Command(
        "score --clouds {d}/clouds --spectra {d}/scio_sample.csv --out {d}/scored",
        ("clouds/donut.ply", "scio_sample.csv"),
        out="scored",
        out_is_folder=True,
        long=True,
    ),
    "train": Command(
        "train --config fast --out {d}/models", (), out="models", out_is_folder=True, long=True
    ),
    "bench sim": Command(
        "bench sim --suite {d}/suite --budget 1 --out {d}/sim.json",
        ("suite/manifest.json",),
        out="sim.json",
        long=True,
    ),
    "suite build": Command(
        "suite build --suite paper-sim --tools hit --per-tool 1 --max-attempts 1 --out {d}/built",
        (),
        out="built",
        out_is_folder=True,
        long=True,
    ),
    "suite faults": Command(
        "suite faults --from {d}/suite --out {d}/faults",
        ("suite/manifest.json",),
        out="faults",
        out_is_folder=True,
        long=True,
    ),
    "suite verify": Command(
        "suite verify {d}/suite --out {d}/verify.json",
        ("suite/manifest.json", f"suite/{SUITE_SCENE}.verification.json"),
        out="verify.json",
        long=True,
    ),
}


def _copy_inputs(shared: Path, folder: Path) -> None:
    """Copy every command's real inputs into ``folder``."""
    cooking = shared / "robogyver" / "pddl" / "cooking"
    shutil.copy2(cooking / "domain.pddl", folder / "domain.pddl")
    shutil.copy2(cooking / "flip" / "task01.pddl", folder / "task01.pddl")
    shutil.copy2(shared / "examples" / "flip_example.json", folder / "flip_example.json")
    shutil.copytree(shared / "robogyver" / "pddl", folder / "pddl")  # bench real wants all six
    (folder / "sets").mkdir()
    shutil.copy2(shared / "examples" / "flip_example.json", folder / "sets" / "flip.json")
    shutil.copytree(shared / "robogyver" / "scores", folder / "scores")
    (folder / "clouds").mkdir()
    shutil.copy2(shared / "real_scans" / "donut.ply", folder / "clouds" / "donut.ply")
    shutil.copy2(SCENARIO, folder / "scenario.json")
    shutil.copy2(HIT, folder / "hit.json")
    shutil.copy2(RESULTS, folder / "results.json")
    shutil.copy2(shared / "real_scans" / "scio_sample.csv", folder / "scio_sample.csv")
    write_trace(folder / "run.jsonl", EVENTS)
    suite = folder / "suite"
    suite.mkdir()
    manifest = json.loads((SUITE / "manifest.json").read_text(encoding="utf-8"))
    manifest["scenes"] = [e for e in manifest["scenes"] if e["scenario"] == SUITE_SCENE]
    manifest.update(accepted=1, tools=["hit"], per_tool=1)
    for entry in manifest["scenes"]:
        for key in ("file", "verification"):
            shutil.copy2(SUITE / entry[key], suite / entry[key])
    (suite / "manifest.json").write_text(json.dumps(manifest), encoding="utf-8")


def _hostile_classes(command: Command) -> list[str]:
    """Return the hostile changes that apply to ``command``."""
    classes = []
    if command.inputs:
        classes = ["bad byte"] if command.long else ["bad byte", "bom", "truncated"]
    if command.out is not None:
        classes += ["out is the wrong kind", "out under a file"]
    if command.scored:
        classes.append("bad cell")
    return classes


@dataclass(frozen=True)
class Expectation:
    """What a clean answer to a drawn change is: its exit codes and what its error names."""

    codes: tuple[int, ...]
    mention: tuple[str, ...] = ()


def _damage_file(data: st.DataObject, path: Path, how: str) -> Expectation:
    """Put a bad byte or a BOM into ``path`` or cut it, at a drawn offset."""
    content = path.read_bytes()
    if how == "bom":
        path.write_bytes(BOM + content)
        return Expectation((0,))
    at = data.draw(st.integers(0, len(content)), label="offset")
    if how == "bad byte":
        path.write_bytes(content[:at] + b"\xff" + content[at:])
        return Expectation((2,), (path.name,))
    path.write_bytes(content[:at])
    return Expectation((0, 1, 2))


def _bad_cell(data: st.DataObject, folder: Path) -> Expectation:
    """Put NaN, 0.5 or -1 into a drawn cell of a drawn score table."""
    table = data.draw(st.sampled_from(TABLES), label="table")
    value = data.draw(st.sampled_from(["nan", "0.5", "-1"]), label="value")
    path = folder / "scores" / f"{table}.csv"
    lines = path.read_text(encoding="utf-8").splitlines()
    row = data.draw(st.integers(1, len(lines) - 1), label="row")
    cells = lines[row].split(",")
    column = data.draw(st.integers(1, len(cells) - 1), label="column")
    cells[column] = value
    lines[row] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    if value in NEVER_VALID or table in COUNTS_AND_FLAGS:
        return Expectation((2,), (f"{table}.csv",))
    return Expectation((0, 1, 2))  # -1 or 0.5 in shape or material: a judgement of range


def _block_output(command: Command, folder: Path, how: str) -> tuple[Path, Expectation]:
    """Make the command's output path unwritable; return what must stay as it is."""
    assert command.out is not None
    out = folder / command.out
    if how == "out under a file":
        blocker = folder / "afile"
        blocker.write_bytes(b"a file\n")
        return blocker, Expectation((2,), ("afile",))
    if command.out_is_folder:
        out.write_bytes(b"a file, not a folder\n")
    else:
        out.mkdir()
        (out / "kept.txt").write_bytes(b"kept\n")
    return out, Expectation((2,), (command.out,))


def _argv_under_a_file(argv: list[str], folder: Path, out: str) -> list[str]:
    """Return ``argv`` with its output moved under the file ``afile``."""
    return [str(folder / "afile" / out) if arg == str(folder / out) else arg for arg in argv]


def _snapshot(path: Path) -> dict[str, bytes]:
    """Return the bytes of ``path`` (a file, or every file under a folder)."""
    if path.is_file():
        return {"": path.read_bytes()}
    return {str(p.relative_to(path)): p.read_bytes() for p in path.rglob("*") if p.is_file()}


def _temp_files(folder: Path) -> list[str]:
    """Return the temporary files left under ``folder``."""
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if TEMP_NAME.search(p.name))


@pytest.mark.parametrize("name", sorted(COMMANDS))
@settings(
    max_examples=6,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(data=st.data())
def test_fast_commands_answer_hostile_inputs_in_one_line(
    name: str, data: st.DataObject, shared_data: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    command = COMMANDS[name]
    how = data.draw(st.sampled_from(_hostile_classes(command)), label="hostile")
    with tempfile.TemporaryDirectory() as temporary:
        folder = Path(temporary)
        _copy_inputs(shared_data, folder)
        argv = command.argv(folder)
        kept: Path | None = None
        if how in ("bad byte", "bom", "truncated"):
            target = data.draw(st.sampled_from(command.inputs), label="file")
            expected = _damage_file(data, folder / target, how)
        elif how == "bad cell":
            expected = _bad_cell(data, folder)
        else:
            kept, expected = _block_output(command, folder, how)
            if how == "out under a file":
                argv = _argv_under_a_file(argv, folder, str(command.out))
        before = _snapshot(kept) if kept is not None else None
        capsys.readouterr()
        code = main(argv)
        out, err = capsys.readouterr()
        verdict = judge(expected.codes, expected.mention, Outcome(code, err, stdout=out))
        assert verdict.clean, f"{name}, {how}: {verdict.why}"
        assert not _temp_files(folder), f"{name}, {how}: temporary files left"
        if kept is not None:
            assert _snapshot(kept) == before, f"{name}, {how}: {kept.name} was changed"


def test_the_copied_inputs_are_accepted_as_they_are(
    shared_data: Path, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    from toolsmith.executive.lab.scene_records import read_verification
    from toolsmith.executive.lab.suite_manifest import read_suite_folder
    from toolsmith.perception.material.spectra import read_scio_csv
    from toolsmith.worlds.scenario import load_scenario

    _copy_inputs(shared_data, tmp_path)
    for name, command in COMMANDS.items():
        if command.long:  # a simulation or a training: their inputs are read below instead
            continue
        assert main(command.argv(tmp_path)) == 0, name
        assert "toolsmith: error" not in capsys.readouterr().err, name
    long_inputs = {i for c in COMMANDS.values() if c.long for i in c.inputs}
    suite_files = {"suite/manifest.json", f"suite/{SUITE_SCENE}.verification.json"}
    plain = {"hit.json", "scenario.json", "clouds/donut.ply", "scio_sample.csv"}
    assert long_inputs == plain | suite_files
    assert load_scenario(tmp_path / "hit.json").name == "woodworking-hit-nail"
    assert len(read_scio_csv(tmp_path / "scio_sample.csv").object_names) > 0
    _, entries = read_suite_folder(tmp_path / "suite", "SUITE", ("scenario", "file"))
    assert [entry.scenario for _, entry in entries] == [SUITE_SCENE]
    verification = read_verification(tmp_path / "suite" / f"{SUITE_SCENE}.verification.json")
    assert verification.verification.scenario == SUITE_SCENE
