"""Hostile cases of classes ``encodings`` and ``pipes``: damaged text files and a closed stdout.

Each text file a command reads (a scenario, a suite manifest, a results file, PDDL, a score
table, a SCiO export, a ``.ply`` header, an operator script, a scene-set manifest, a trace) gets
one byte that is not UTF-8 (a clean answer: one line naming the file and the byte, exit 2, the file
untouched) and, on the cheapest command that reads it, a UTF-8 byte-order mark
(a clean answer: the command works as on the plain file). Every printing command also runs with
its stdout a pipe whose reader has gone (a clean answer: exit 141, no traceback).
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from benchmarks.hostile_judge import EXIT_BAD_INPUT, EXIT_BROKEN_PIPE, Case
from benchmarks.hostile_outputs import SHIPPED_RESULTS, partial_results
from benchmarks.hostile_setup import (
    SCENARIOS,
    Fixtures,
    args,
    check_no_temp_files,
    check_unchanged,
    with_bad_byte,
    with_bom,
)

__all__ = ["PRINTERS", "READERS", "Reader", "encoding_case", "pipe_case"]

Damage = Callable[[Path, Path], Path]
"""(source, copy) -> the copy, written damaged."""
Build = Callable[[Fixtures, Path, Damage], tuple[list[str], Path]]
"""(fixtures, case folder, damage) -> (argv, the damaged file)."""


@dataclass(frozen=True)
class Reader:
    """A text file read by a command, and how to run the command on a damaged copy.

    Attributes:
        file: What the file is (``scenario``, ``suite manifest``).
        command: The command that reads it.
        build: Copies the inputs into the case folder, damaging the file, and returns the argv.
        bom: Whether the byte-order-mark case runs too (on one command per file).
        anchor: Where the bad byte goes (after this text), default inside a word mid-file.
        timeout_s: The command's longest run.
    """

    file: str
    command: str
    build: Build
    bom: bool = False
    anchor: bytes | None = None
    timeout_s: float = 90.0


def _copy_folder(source: Path, folder: Path, name: str) -> Path:
    """Copy ``source`` as ``folder/name`` and return the copy."""
    return Path(shutil.copytree(source, folder / name))


def _scenario(name: str, template: str) -> Build:
    """A command on a damaged copy of built-in scenario ``name`` (``{scenario}`` in argv)."""

    def build(fx: Fixtures, folder: Path, damage: Damage) -> tuple[list[str], Path]:
        copy = damage(SCENARIOS / f"{name}.json", folder / f"{name}.json")
        return args(template, scenario=copy, folder=folder), copy

    return build


def _manifest(template: str) -> Build:
    """A suite command on a copy of the one-scene suite with its manifest damaged."""

    def build(fx: Fixtures, folder: Path, damage: Damage) -> tuple[list[str], Path]:
        suite = _copy_folder(fx.suite1(), folder, "suite")
        manifest = damage(suite / "manifest.json", suite / "manifest.json")
        return args(template, suite=suite, folder=folder), manifest

    return build


def _report(fx: Fixtures, folder: Path, damage: Damage) -> tuple[list[str], Path]:
    results = damage(SHIPPED_RESULTS, folder / "results.json")
    return args(
        "report {results} --out {folder}/report.md", results=results, folder=folder
    ), results


def _resume(fx: Fixtures, folder: Path, damage: Damage) -> tuple[list[str], Path]:
    partial_results(fx, folder / "partial.json")
    results = damage(folder / "partial.json", folder / "sim.json")
    template = "bench sim --suite {suite} --budget 1 --out {results}"
    return args(template, suite=fx.suite2(), results=results), results


def _plan(which: str) -> Build:
    """``plan`` on the flip task with its domain or problem damaged."""

    def build(fx: Fixtures, folder: Path, damage: Damage) -> tuple[list[str], Path]:
        cooking = fx.shared("robogyver", "pddl", "cooking")
        domain, problem = cooking / "domain.pddl", cooking / "flip" / "task01.pddl"
        if which == "domain":
            domain = file = damage(domain, folder / "domain.pddl")
        else:
            problem = file = damage(problem, folder / "task01.pddl")
        return args("plan {domain} {problem}", domain=domain, problem=problem), file

    return build


def _real_inputs(fx: Fixtures) -> dict[str, Path]:
    """The PDDL, score-table and scene-set folders ``bench real`` and ``plan`` read."""
    return {
        "pddl": fx.shared("robogyver", "pddl"),
        "scores": fx.shared("robogyver", "scores"),
        "sets": fx.sets1(),
    }


DAMAGED_IN = {"pddl": "cooking/domain.pddl", "scores": "shape.csv", "sets": "flip_example.json"}
"""The file damaged in each folder of :func:`_real_inputs`."""


def _damaged_folder(
    fx: Fixtures, folder: Path, damage: Damage, which: str
) -> tuple[dict[str, Path], Path]:
    """Return :func:`_real_inputs` with folder ``which`` a copy whose file is damaged."""
    inputs = _real_inputs(fx)
    inputs[which] = _copy_folder(inputs[which], folder, which)
    file = inputs[which] / DAMAGED_IN[which]
    return inputs, damage(file, file)


def _bench_real(which: str) -> Build:
    """``bench real`` on the flip example with the PDDL, a score table or the set damaged."""

    def build(fx: Fixtures, folder: Path, damage: Damage) -> tuple[list[str], Path]:
        inputs, file = _damaged_folder(fx, folder, damage, which)
        template = "bench real --sets {sets} --pddl {pddl} --scores {scores} --budget 1 --out {out}"
        return args(template, out=folder / "real.json", **inputs), file

    return build


def _plan_scored(which: str) -> Build:
    """``plan`` of the flip task scored, with a score table or the scene set damaged."""

    def build(fx: Fixtures, folder: Path, damage: Damage) -> tuple[list[str], Path]:
        inputs, file = _damaged_folder(fx, folder, damage, which)
        template = (
            "plan {pddl}/cooking/domain.pddl {pddl}/cooking/flip/task01.pddl --scores {scores} "
            "--set {sets}/flip_example.json"
        )
        return args(template, **inputs), file

    return build


def _bench_sets(fx: Fixtures, folder: Path, damage: Damage) -> tuple[list[str], Path]:
    inputs, file = _damaged_folder(fx, folder, damage, "scores")
    template = "bench sets --scores {scores} --per-tool 1 --out {out}"
    return args(template, scores=inputs["scores"], out=folder / "sets"), file


def _score(which: str) -> Build:
    """``score`` of the real scans with the SCiO export, a cloud or the magnets table damaged."""

    def build(fx: Fixtures, folder: Path, damage: Damage) -> tuple[list[str], Path]:
        scans = fx.shared("real_scans")
        spectra = scans / "scio_sample.csv"
        template = "score --clouds {scans} --spectra {spectra} --out {out}"
        if which == "spectra":
            file = spectra = damage(spectra, folder / "scio_sample.csv")
        elif which == "ply":
            scans = _copy_folder(scans, folder, "clouds")
            file = damage(scans / "donut.ply", scans / "donut.ply")
        else:
            file = damage(fx.shared("robogyver", "scores", "magnets.csv"), folder / "magnets.csv")
            template += " --magnets {magnets}"
        argv = args(template, scans=scans, spectra=spectra, out=folder / "scores", magnets=file)
        return argv, file

    return build


def _memo_source(fx: Fixtures, folder: Path, damage: Damage) -> tuple[list[str], Path]:
    """``bench sim --config memo`` whose ``--memo-from`` suite has its manifest damaged."""
    memo = _copy_folder(fx.built_suite(), folder, "memo")
    manifest = damage(memo / "manifest.json", memo / "manifest.json")
    template = ("bench sim --suite {suite} --config memo --memo-from {memo} --budget 1 "
                "--out {folder}/sim.json")  # fmt: skip
    return args(template, suite=fx.suite1(), memo=memo, folder=folder), manifest


def _features(fx: Fixtures, folder: Path, damage: Damage) -> tuple[list[str], Path]:
    clouds = _copy_folder(fx.clouds2(), folder, "clouds")
    file = damage(clouds / "donut.ply", clouds / "donut.ply")
    return args(
        "features --clouds {clouds} --out {folder}/esf.csv", clouds=clouds, folder=folder
    ), file


def _operator(fx: Fixtures, folder: Path, damage: Damage) -> tuple[list[str], Path]:
    (folder / "plain.txt").write_bytes(b"approve\n")
    script = damage(folder / "plain.txt", folder / "decisions.txt")
    template = "run cooking-flip-eggs --budget 1 --operator {script} --trace {folder}/run.jsonl"
    return args(template, script=script, folder=folder), script


def _replay(fx: Fixtures, folder: Path, damage: Damage) -> tuple[list[str], Path]:
    trace = damage(fx.trace(), folder / "run.jsonl")
    return ["replay", str(trace)], trace


RUN = "run {scenario} --budget 1 --trace {folder}/run.jsonl"
TRY = "try {scenario} metal_square wood_long_endPoint"
SNAPSHOT = "snapshot {scenario} --out {folder}/snap.png"
SIM = "bench sim --suite {suite} --budget 1 --out {folder}/sim.json"
FAULTS = "suite faults --from {suite} --out {folder}/faults"
VERIFY = "suite verify {suite} --out {folder}/verify.json"
DOMAIN, PROBLEM = b"(define (domain ", b"(define (problem "
READERS: tuple[Reader, ...] = (
    Reader("scenario", "run", _scenario("cooking-flip-eggs", RUN)),
    Reader("scenario", "tree", _scenario("cooking-flip-eggs", "tree {scenario}"), bom=True),
    Reader("scenario", "try", _scenario("woodworking-hit-nail", TRY)),
    Reader("scenario", "snapshot", _scenario("cooking-flip-eggs", SNAPSHOT), bom=True),
    Reader("suite manifest", "bench sim", _manifest(SIM)),
    Reader("suite manifest", "suite faults", _manifest(FAULTS)),
    Reader("suite manifest", "suite verify", _manifest(VERIFY), bom=True),
    Reader("memo source manifest", "bench sim --config memo", _memo_source),
    Reader("results file", "report", _report, bom=True),
    Reader("results file", "bench sim (resume)", _resume, bom=True),
    Reader("PDDL domain", "plan", _plan("domain"), bom=True, anchor=DOMAIN),
    Reader("PDDL problem", "plan", _plan("problem"), bom=True, anchor=PROBLEM),
    Reader("PDDL domain", "bench real", _bench_real("pddl"), bom=True, anchor=DOMAIN),
    Reader("score table", "plan", _plan_scored("scores"), bom=True, anchor=b"hotdog"),
    Reader("score table", "bench real", _bench_real("scores"), anchor=b"hotdog"),
    Reader("score table", "bench sets", _bench_sets, bom=True, anchor=b"hotdog"),
    Reader("SCiO spectra", "score", _score("spectra"), bom=True, anchor=b"name, Robo"),
    Reader("ply header", "features", _features, bom=True, anchor=b"comment "),
    Reader("ply header", "score", _score("ply"), anchor=b"comment "),
    Reader("magnets table", "score", _score("magnets"), anchor=b"Name,mag"),
    Reader("operator script", "run", _operator, bom=True, anchor=b"appr"),
    Reader("scene set", "plan", _plan_scored("sets"), bom=True, anchor=b'"tool": "fl'),
    Reader("scene set", "bench real", _bench_real("sets"), anchor=b'"tool": "fl'),
    Reader("trace", "replay", _replay, bom=True, anchor=b'"scenario": "cook'),
)
"""Every text file a command reads, with the command (or commands) that read it."""


def encoding_case(reader: Reader, damage: str) -> Callable[[Fixtures, Path], Case]:
    """Return the builder of ``reader``'s case with a ``bad byte`` or a ``bom``."""

    def damaged(source: Path, copy: Path) -> Path:
        data = source.read_bytes()
        copy.parent.mkdir(parents=True, exist_ok=True)
        bad = damage == "bad byte"
        copy.write_bytes(with_bad_byte(data, reader.anchor) if bad else with_bom(data))
        return copy

    def build(fx: Fixtures, folder: Path) -> Case:
        argv, file = reader.build(fx, folder, damaged)
        if damage == "bom":
            return Case(tuple(argv), folder, (0,), timeout_s=reader.timeout_s,
                        checks=(check_no_temp_files(folder),))  # fmt: skip
        checks = (check_unchanged(file), check_no_temp_files(folder))
        return Case(tuple(argv), folder, (EXIT_BAD_INPUT,), mention=(file.name, "byte"),
                    timeout_s=reader.timeout_s, checks=checks)  # fmt: skip

    return build


Printer = Callable[[Fixtures, Path], list[str]]
"""(fixtures, case folder) -> the argv of a printing command."""


def _printer(template: str) -> Printer:
    """Return a printer filling ``template`` with the shared inputs and the case folder."""

    def argv(fx: Fixtures, folder: Path) -> list[str]:
        values: dict[str, object] = {"folder": folder, "results": SHIPPED_RESULTS}
        if "{suite}" in template:
            values["suite"] = fx.suite1()
        if "{trace}" in template:
            values["trace"] = fx.trace()
        if "{clouds}" in template:
            values["clouds"] = fx.clouds2()
        if "{scans}" in template:
            values["scans"] = fx.shared("real_scans")
        if "{pddl}" in template or "{scores}" in template:
            values.update(_real_inputs(fx))
        if "{built}" in template:
            values["built"] = _copy_folder(fx.built_suite(), folder, "built")
        return args(template, **values)

    return argv


PRINTERS: dict[str, Printer] = {
    "--help": _printer("--help"),
    "plan": _printer("plan"),
    "plan --json": _printer("plan --json"),
    "scenarios": _printer("scenarios"),
    "tree": _printer("tree cooking-flip-eggs"),
    "replay": _printer("replay {trace}"),
    "report": _printer("report {results} --out {folder}/r.md"),
    "bench real": _printer(
        "bench real --sets {sets} --pddl {pddl} --scores {scores} --budget 1 "
        "--out {folder}/real.json"
    ),
    "bench sets": _printer("bench sets --scores {scores} --per-tool 1 --out {folder}/sets"),
    "bench sim": _printer("bench sim --suite {suite} --budget 1 --out {folder}/sim.json"),
    "features": _printer("features --clouds {clouds} --out {folder}/esf.csv"),
    "score": _printer(
        "score --clouds {scans} --spectra {scans}/scio_sample.csv --out {folder}/scores"
    ),
    "snapshot": _printer("snapshot cooking-flip-eggs --out {folder}/s.png"),
    "try": _printer("try woodworking-hit-nail metal_square wood_long_endPoint"),
    "run": _printer("run cooking-flip-eggs --budget 1 --trace {folder}/run.jsonl"),
    "suite build": _printer(
        "suite build --suite paper-sim --tools hit --per-tool 1 --max-attempts 1 --out {built}"
    ),
    "suite faults": _printer("suite faults --from {suite} --out {folder}/faults"),
    "suite verify": _printer("suite verify {suite} --out {folder}/verify.json"),
}
"""Every command that prints, run cheaply."""


def pipe_case(command: str) -> Callable[[Fixtures, Path], Case]:
    """Return the builder of ``command`` run with its stdout a pipe nobody reads any more."""

    def build(fx: Fixtures, folder: Path) -> Case:
        argv = PRINTERS[command](fx, folder)
        # argparse drops a failed write of its help by design: quiet, exit 0, is fine there
        expected = (0, EXIT_BROKEN_PIPE) if command == "--help" else (EXIT_BROKEN_PIPE,)
        return Case(tuple(argv), folder, expected, timeout_s=90, closed_stdout=True,
                    checks=(check_no_temp_files(folder),))  # fmt: skip

    return build
