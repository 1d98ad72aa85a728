"""Every hostile case, by class, and the cases of ``resume``, ``processes``, ``bounds``, ``silent``.

:func:`specs` lists the cases of every class; ``outputs`` come from
:mod:`benchmarks.hostile_outputs`, ``encodings`` and ``pipes`` from
:mod:`benchmarks.hostile_encodings`. Each is built in its own temporary folder just before it
runs, from the shipped data (``worlds/data``) and the recorded data (``../shared/data``).
"""

from __future__ import annotations

import json
import shutil
import signal
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from benchmarks.hostile_encodings import PRINTERS, READERS, encoding_case, pipe_case
from benchmarks.hostile_judge import EXIT_BAD_INPUT, KILLED, Case, Stop
from benchmarks.hostile_outputs import SITUATIONS, WRITERS, output_case, partial_results
from benchmarks.hostile_setup import (
    REPO,
    Fixtures,
    args,
    check_cases_kept,
    check_no_temp_files,
    check_trace_stopped,
    check_unchanged,
    count_cases,
    descendants,
)

__all__ = ["CLASSES", "Spec", "specs"]

CLASSES = ("outputs", "resume", "processes", "encodings", "pipes", "bounds", "silent")
"""The hostile classes of issue 16, in its order (its class (d) split into encodings and pipes)."""

TIME_LIMIT_S = 5.0
"""``plan --time-limit`` of the bounds case."""
TIME_SLACK_S = 10.0
"""What the bounds case allows past the limit: start-up, parsing the answer, a slow machine."""
EXTRA_OBJECTS = 1000
RESULTS = REPO / "benchmarks" / "results"

Check = Callable[[], str | None]


@dataclass(frozen=True)
class Spec:
    """A case before it is built: its class, name and how to build it in a folder."""

    klass: str
    name: str
    build: Callable[[Fixtures, Path], Case]


def _refusal(argv: list[str], folder: Path, mention: str, *checks: Check) -> Case:
    """Return a case whose clean answer is a refusal before any work, naming ``mention``."""
    return Case(tuple(argv), folder, (EXIT_BAD_INPUT,), mention=(mention,), before_work=True,
                timeout_s=150, checks=checks)  # fmt: skip


def _another_suites_results(fx: Fixtures, folder: Path) -> Case:
    """Resume a one-scene suite from the results of the 60-scene folder of the same suite name."""
    out = folder / "others.json"
    shutil.copy2(RESULTS / "sim_paper_fsh.json", out)
    argv = args("bench sim --suite {suite} --out {out}", suite=fx.suite1(), out=out)
    return _refusal(argv, folder, out.name, check_unchanged(out))


def _another_benchmarks_file(fx: Fixtures, folder: Path) -> Case:
    """``bench sim --out`` names another benchmark's results file (the planner's)."""
    out = folder / "planner.json"
    shutil.copy2(RESULTS / "planner.json", out)
    argv = args("bench sim --suite {suite} --budget 1 --out {out}", suite=fx.suite1(), out=out)
    return _refusal(argv, folder, out.name, check_unchanged(out))


def _case_without_success(fx: Fixtures, folder: Path) -> Case:
    """Resume from a results file one of whose stored cases has no ``success``."""
    out = folder / "sim.json"
    partial_results(fx, out)
    results = json.loads(out.read_text(encoding="utf-8"))
    del results["cases"][0]["success"]
    out.write_text(json.dumps(results, indent=1) + "\n", encoding="utf-8")
    argv = args("bench sim --suite {suite} --budget 1 --out {out}", suite=fx.suite2(), out=out)
    return _refusal(argv, folder, "success", check_unchanged(out))


def _build_into_another_suite(fx: Fixtures, folder: Path) -> Case:
    """``suite build --suite adapt-sim`` pointed at a paper-sim folder."""
    built = Path(shutil.copytree(fx.built_suite(), folder / "paper-sim"))
    argv = args("suite build --suite adapt-sim --tools fasten --per-tool 1 --max-attempts 1 "
                "--out {out}", out=built)  # fmt: skip
    return _refusal(argv, folder, "paper-sim", check_unchanged(built))


def _smaller_build_of_the_same_suite(fx: Fixtures, folder: Path) -> Case:
    """``suite build`` of other scenes into a paper-sim folder (its manifest would lose them)."""
    built = Path(shutil.copytree(fx.built_suite(), folder / "paper-sim"))
    argv = args("suite build --suite paper-sim --tools screw --per-tool 1 --max-attempts 1 "
                "--out {out}", out=built)  # fmt: skip
    return _refusal(argv, folder, "would drop", check_unchanged(built))


def _scenes_without_parameters(fx: Fixtures, folder: Path) -> Case:
    """``suite build`` into a folder of verified scenes with no ``parameters.json`` (retired)."""
    built = Path(shutil.copytree(fx.built_suite(), folder / "paper-sim"))
    (built / "parameters.json").unlink()
    argv = args("suite build --suite paper-sim --tools hit --per-tool 1 --max-attempts 1 "
                "--out {out}", out=built)  # fmt: skip
    return _refusal(argv, folder, "parameters.json", check_unchanged(built))


def _unfinished_new_parameters(fx: Fixtures, folder: Path) -> Case:
    """``suite build`` into a folder whose ``--update --new-parameters`` was interrupted."""
    built = Path(shutil.copytree(fx.built_suite(), folder / "paper-sim"))
    parameters = json.loads((built / "parameters.json").read_text(encoding="utf-8"))
    parameters["updating"] = "2026-12-21T06:00:00+00:00"
    (built / "parameters.json").write_text(json.dumps(parameters), encoding="utf-8")
    argv = args("suite build --suite paper-sim --tools hit --per-tool 1 --max-attempts 1 "
                "--out {out}", out=built)  # fmt: skip
    return _refusal(argv, folder, "did not finish", check_unchanged(built))


def _workers_up(count: int) -> Callable[[int], bool]:
    """Return a readiness test: the command has ``count`` descendant processes."""
    return lambda pid: len(descendants(pid)) >= count


def _sigkill_pool(fx: Fixtures, folder: Path) -> Case:
    """SIGKILL the parent of ``bench sim --jobs 2``: its workers must not outlive it."""
    argv = args("bench sim --suite {suite} --jobs 2 --budget 1 --out {out}",
                suite=fx.suite2(), out=folder / "sim.json")  # fmt: skip
    stop = Stop(int(signal.SIGKILL), _workers_up(2), wait_s=40, workers=True)
    return Case(tuple(argv), folder, (KILLED,), timeout_s=90, stop=stop)


def _stop_case(command: str, signum: signal.Signals) -> Callable[[Fixtures, Path], Case]:
    """Return the builder of ``command`` stopped by ``signum`` once it is under way."""

    def build(fx: Fixtures, folder: Path) -> Case:
        argv, ready, checks = _long_command(command, fx, folder)
        stop = Stop(int(signum), ready, wait_s=60, workers=True)
        checks = (*checks, check_no_temp_files(folder))
        return Case(tuple(argv), folder, (128 + int(signum),), timeout_s=120, stop=stop,
                    checks=checks)  # fmt: skip

    return build


Ready = Callable[[int], bool]


def _trace_ticked(trace: Path) -> Ready:
    """Return a readiness test: the run's trace (``.partial`` until it closes) has a tick."""
    live = trace.with_name(trace.name + ".partial")
    return lambda pid: live.is_file() and '"tick"' in live.read_text(errors="replace")


def _saved(results: Path) -> Ready:
    """Return a readiness test: the results file holds a first case."""
    return lambda pid: count_cases(results) >= 1


def _drafting(suite: Path) -> Ready:
    """Return a readiness test: ``suite build`` verifies a draft of its next scene."""
    return lambda pid: any((suite / ".work").glob("*.json"))


def _long_command(
    command: str, fx: Fixtures, folder: Path
) -> tuple[list[str], Ready, tuple[Check, ...]]:
    """Return a long ``command``'s argv, when it is far enough along, and what must be kept."""
    if command == "run":
        trace = folder / "run.jsonl"
        argv = args("run cooking-flip-eggs --trace {trace}", trace=trace)
        return argv, _trace_ticked(trace), (check_trace_stopped(trace),)
    if command == "bench sim":
        out = folder / "sim.json"
        argv = args("bench sim --suite {suite} --budget 1 --out {out}", suite=fx.suite2(), out=out)
        return argv, _saved(out), (check_cases_kept(out, 1),)
    if command == "bench real":
        out = folder / "real.json"
        argv = args("bench real --sets {sets} --pddl {pddl} --scores {scores} --config h "
                    "--out {out}", sets=fx.sets60(), pddl=fx.shared("robogyver", "pddl"),
                    scores=fx.shared("robogyver", "scores"), out=out)  # fmt: skip
        return argv, _saved(out), (check_cases_kept(out, 1),)
    # suite build, resuming a folder whose first scene is done: that scene must be kept
    built = Path(shutil.copytree(fx.built_suite(), folder / "built"))
    argv = args("suite build --suite paper-sim --tools hit --per-tool 2 --max-attempts 2 "
                "--out {out}", out=built)  # fmt: skip
    done = [built / "paper-sim-hit-00.json", built / "paper-sim-hit-00.verification.json"]
    return argv, _drafting(built), tuple(check_unchanged(path) for path in done)


def _many_objects(fx: Fixtures, folder: Path) -> Case:
    """``plan --time-limit`` on the flip task with a thousand more objects on the table."""
    root = fx.shared("robogyver", "pddl", "cooking")
    text = (root / "flip" / "task01.pddl").read_text(encoding="utf-8")
    names = [f"extra{i}" for i in range(EXTRA_OBJECTS)]
    facts = "\n".join(f"\t\t(atLoc {name} table) (isPourable {name})" for name in names)
    text = text.replace("oil-can - spray", f"oil-can - spray\n\t\t{' '.join(names)} - obj", 1)
    text = text.replace("(:init", f"(:init\n{facts}", 1)
    problem = folder / "task01.pddl"
    problem.write_text(text, encoding="utf-8")
    argv = ("plan", str(root / "domain.pddl"), str(problem), "--time-limit", str(TIME_LIMIT_S))
    return Case(argv, folder, (0, 1), timeout_s=TIME_LIMIT_S + TIME_SLACK_S)


def _ply_rows(path: Path) -> tuple[list[str], list[list[str]], list[str]]:
    """Split an ASCII ``.ply`` into its header lines, vertex rows and the lines after them."""
    lines = path.read_text(encoding="utf-8").splitlines()
    end = lines.index("end_header") + 1
    count = next(int(line.split()[2]) for line in lines if line.startswith("element vertex"))
    rows = [line.split() for line in lines[end : end + count]]
    return lines[:end], rows, lines[end + count :]


def _bad_cloud(how: str, command: str) -> Callable[[Fixtures, Path], Case]:
    """Return the builder of ``command`` on the real scans, donut.ply ``huge`` or ``degenerate``."""

    def build(fx: Fixtures, folder: Path) -> Case:
        scans = fx.shared("real_scans")
        keep = "donut.ply" if command == "features" else "*.ply"
        clouds = folder / "clouds"
        clouds.mkdir()
        for cloud in scans.glob(keep):
            shutil.copy2(cloud, clouds / cloud.name)
        header, rows, rest = _ply_rows(clouds / "donut.ply")
        first = rows[0][:3]
        for row in rows:
            row[:3] = [f"{float(v) * 1e12:.6g}" for v in row[:3]] if how == "huge" else first
        body = [" ".join(row) for row in rows]
        (clouds / "donut.ply").write_text("\n".join(header + body + rest) + "\n", encoding="utf-8")
        template = "features --clouds {clouds} --out {out}/esf.csv"
        if command == "score":
            template = "score --clouds {clouds} --spectra {spectra} --out {out}/scores"
        argv = args(template, clouds=clouds, spectra=scans / "scio_sample.csv", out=folder)
        return Case(tuple(argv), folder, (EXIT_BAD_INPUT,), mention=("donut.ply",), timeout_s=90,
                    checks=(check_no_temp_files(folder),))  # fmt: skip

    return build


def _set_cell(table: Path, row: str, value: str) -> None:
    """Set the last cell of the row of object ``row`` in a score table to ``value``."""
    lines = table.read_text(encoding="utf-8").splitlines()
    for i, line in enumerate(lines):
        if line.split(",")[0].strip() == f"{row}.ply":
            lines[i] = ",".join([*line.split(",")[:-1], value])
    table.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _scored(command: str, fx: Fixtures, folder: Path, scores: Path, manifest: Path) -> list[str]:
    """Return ``plan`` (the flip task), ``bench real`` or ``bench sets`` reading ``scores``."""
    pddl = fx.shared("robogyver", "pddl")
    if command == "plan":
        return args("plan {d}/cooking/domain.pddl {d}/cooking/flip/task01.pddl --scores {scores} "
                    "--set {set}", d=pddl, scores=scores, set=manifest)  # fmt: skip
    if command == "bench sets":
        return args("bench sets --scores {scores} --per-tool 1 --out {out}/sets",
                    scores=scores, out=folder)  # fmt: skip
    sets = folder / "sets"
    sets.mkdir(exist_ok=True)
    shutil.copy2(manifest, sets / manifest.name)
    template = "bench real --sets {sets} --pddl {pddl} --scores {scores} --budget 1 --out {out}"
    return args(template, sets=sets, pddl=pddl, scores=scores, out=folder / "real.json")


def _bad_table(table: str, value: str, command: str) -> Callable[[Fixtures, Path], Case]:
    """Return the builder of ``command`` with metal_square's cell in ``table`` set to ``value``."""

    def build(fx: Fixtures, folder: Path) -> Case:
        scores = Path(shutil.copytree(fx.shared("robogyver", "scores"), folder / "scores"))
        _set_cell(scores / f"{table}.csv", "metal_square", value)
        argv = _scored(command, fx, folder, scores, fx.shared("examples", "flip_example.json"))
        return _refusal(argv, folder, table)

    return build


def _magnets_half_for_score(fx: Fixtures, folder: Path) -> Case:
    """``score --magnets`` with a magnet count of 0.5."""
    magnets = folder / "magnets.csv"
    shutil.copy2(fx.shared("robogyver", "scores", "magnets.csv"), magnets)
    _set_cell(magnets, "donut", "0.5")
    scans = fx.shared("real_scans")
    argv = args("score --clouds {scans} --spectra {scans}/scio_sample.csv --magnets {magnets} "
                "--out {out}/scores", scans=scans, magnets=magnets, out=folder)  # fmt: skip
    return _refusal(argv, folder, "magnets")


def _eleven_objects(command: str) -> Callable[[Fixtures, Path], Case]:
    """Return the builder of ``command`` on a flip manifest with an eleventh object."""

    def build(fx: Fixtures, folder: Path) -> Case:
        example = fx.shared("examples", "flip_example.json")
        manifest = json.loads(example.read_text(encoding="utf-8"))
        manifest["objects"].append("hotdog")
        path = folder / "flip_eleven.json"
        path.write_text(json.dumps(manifest) + "\n", encoding="utf-8")
        argv = _scored(command, fx, folder, fx.shared("robogyver", "scores"), path)
        return _refusal(argv, folder, "objects")

    return build


def _another_tools_manifest(fx: Fixtures, folder: Path) -> Case:
    """``plan`` the hammer task with the spatula's scene set."""
    argv = args("plan {d}/domain.pddl {d}/hit/task01.pddl --scores {scores} --set {set}",
                d=fx.shared("robogyver", "pddl", "assembly"),
                scores=fx.shared("robogyver", "scores"),
                set=fx.shared("examples", "flip_example.json"))  # fmt: skip
    return _refusal(argv, folder, "tool")


def _situation_name(folder_output: bool, situation: str) -> str:
    """Name the wrong-kind situation by what ``--out`` is."""
    if situation != "out is the wrong kind":
        return situation
    return "out is a file" if folder_output else "out is a folder"


def _outputs() -> list[Spec]:
    return [
        Spec("outputs", f"{w.command}: {_situation_name(w.folder, s)}", output_case(w, s))
        for w in WRITERS
        for s in SITUATIONS
    ]


def _encodings() -> list[Spec]:
    found = []
    for reader in READERS:
        name = f"{reader.file}: {{}}: {reader.command}"
        found.append(Spec("encodings", name.format("bad byte"), encoding_case(reader, "bad byte")))
        if reader.bom:
            found.append(Spec("encodings", name.format("BOM"), encoding_case(reader, "bom")))
    return found


def specs() -> list[Spec]:
    """Return every hostile case, class by class (:data:`CLASSES`)."""
    processes = [Spec("processes", "bench sim --jobs 2: SIGKILL parent", _sigkill_pool)]
    for command in ("run", "bench sim", "bench real", "suite build"):
        for signum in (signal.SIGTERM, signal.SIGHUP):
            processes.append(
                Spec("processes", f"{command}: {signum.name}", _stop_case(command, signum))
            )
    return [
        *_outputs(),
        Spec(
            "resume",
            "bench sim: another folder's results, same suite name",
            _another_suites_results,
        ),
        Spec("resume", "bench sim: another benchmark's results file", _another_benchmarks_file),
        Spec("resume", "bench sim: a stored case without success", _case_without_success),
        Spec("resume", "suite build: adapt-sim into a paper-sim folder", _build_into_another_suite),
        Spec(
            "resume",
            "suite build: fewer scenes into the same suite's folder",
            _smaller_build_of_the_same_suite,
        ),
        Spec(
            "resume",
            "suite build: verified scenes without parameters.json",
            _scenes_without_parameters,
        ),
        Spec(
            "resume",
            "suite build: an interrupted --update --new-parameters",
            _unfinished_new_parameters,
        ),
        *processes,
        *_encodings(),
        *[Spec("pipes", f"closed stdout: {command}", pipe_case(command)) for command in PRINTERS],
        Spec(
            "bounds",
            f"plan --time-limit {TIME_LIMIT_S:g}: {EXTRA_OBJECTS} extra objects",
            _many_objects,
        ),
        Spec("bounds", "score: huge coordinates", _bad_cloud("huge", "score")),
        Spec("bounds", "score: degenerate cloud", _bad_cloud("degenerate", "score")),
        Spec("bounds", "features: huge coordinates", _bad_cloud("huge", "features")),
        Spec("bounds", "features: degenerate cloud", _bad_cloud("degenerate", "features")),
        Spec("silent", "plan: NaN pierce flag", _bad_table("pierce", "nan", "plan")),
        Spec("silent", "bench real: NaN pierce flag", _bad_table("pierce", "nan", "bench real")),
        Spec("silent", "bench sets: NaN pierce flag", _bad_table("pierce", "nan", "bench sets")),
        Spec("silent", "plan: 0.5 magnets", _bad_table("magnets", "0.5", "plan")),
        Spec("silent", "bench real: 0.5 magnets", _bad_table("magnets", "0.5", "bench real")),
        Spec("silent", "score --magnets: 0.5 magnets", _magnets_half_for_score),
        Spec("silent", "plan: 11 objects for a 10-part task", _eleven_objects("plan")),
        Spec("silent", "bench real: 11 objects for a 10-part task", _eleven_objects("bench real")),
        Spec("silent", "plan: the flip set for the hit task", _another_tools_manifest),
    ]
