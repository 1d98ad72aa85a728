"""Hostile cases of class ``outputs``: every writing command pointed at an output it cannot write.

Four situations for each of the twelve writing commands (:data:`WRITERS`): a read-only folder
(a tmpfs remounted read-only, since root ignores ``chmod``), ``--out`` that is a folder where a
file is meant (or a file where a folder is meant), a path under a file, and a full disk (a small
tmpfs filled to the last byte, with the previous output in it). A clean answer is one line,
exit 2, and nothing lost: the previous output and whatever was in the way intact, no temporary
file left.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from benchmarks.hostile_judge import EXIT_BAD_INPUT, Case
from benchmarks.hostile_setup import (
    REPO,
    Fixtures,
    args,
    check_no_temp_files,
    check_unchanged,
    fill,
    mount_tmpfs,
    remount_read_only,
    unmount,
)

__all__ = ["SITUATIONS", "WRITERS", "Writer", "output_case", "partial_results"]

SHIPPED_RESULTS = REPO / "benchmarks" / "results" / "sim_bench_sample.json"
"""A small results file the repository ships (4 cases), read by ``report``."""

Check = Callable[[], str | None]
Argv = Callable[[Fixtures, Path], list[str]]
"""(fixtures, output path) -> the arguments after ``toolsmith``."""


@dataclass(frozen=True)
class Writer:
    """A command that writes, run as cheaply as it runs.

    Attributes:
        command: How the tally names it (``bench real``, ``tree --out``).
        folder: Whether its output is a folder (else a file).
        out_name: The output's name in the case's folder.
        argv: Its arguments for an output path.
        previous: Writes a previous output at the path (a file, or files in the folder).
        timeout_s: Its longest run when it finds the problem only at its first write.
    """

    command: str
    folder: bool
    out_name: str
    argv: Argv
    previous: Callable[[Fixtures, Path], None]
    timeout_s: float = 60.0


def _text(content: bytes) -> Callable[[Fixtures, Path], None]:
    """Return a ``previous`` that writes ``content`` at the output file."""

    def write(fixtures: Fixtures, out: Path) -> None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(content)

    return write


def _inside(name: str, content: bytes) -> Callable[[Fixtures, Path], None]:
    """Return a ``previous`` that writes ``content`` as ``name`` in the output folder."""

    def write(fixtures: Fixtures, out: Path) -> None:
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_bytes(content)

    return write


def partial_results(fixtures: Fixtures, out: Path) -> None:
    """Write the first case of a real two-case ``bench sim`` results file, as an interrupted run."""
    results = json.loads(fixtures.sim_results().read_text(encoding="utf-8"))
    results["cases"] = results["cases"][:1]
    results["complete"] = False
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=1) + "\n", encoding="utf-8")


def _built_suite(fixtures: Fixtures, out: Path) -> None:
    """Copy a suite folder that the ``suite build`` writer finds complete into ``out``."""
    shutil.copytree(fixtures.built_suite(), out, dirs_exist_ok=True)


def _template(template: str) -> Argv:
    """Return an ``argv`` filling ``template`` with the output and the inputs it names."""

    def argv(fx: Fixtures, out: Path) -> list[str]:
        values: dict[str, object] = {"out": out, "results": SHIPPED_RESULTS}
        if "{pddl}" in template:
            values.update(pddl=fx.shared("robogyver", "pddl"), sets=fx.sets1())
        if "{scores}" in template:
            values["scores"] = fx.shared("robogyver", "scores")
        if "{scans}" in template:
            values["scans"] = fx.shared("real_scans")
        if "{clouds}" in template:
            values["clouds"] = fx.clouds2()
        if "{suite1}" in template:
            values["suite1"] = fx.suite1()
        if "{suite2}" in template:
            values["suite2"] = fx.suite2()
        return args(template, **values)

    return argv


PREVIOUS_JSON = _text(b'{"previous": true}\n')
WRITERS: tuple[Writer, ...] = (
    Writer("bench real", False, "real.json", _template(
        "bench real --sets {sets} --pddl {pddl} --scores {scores} --budget 1 --out {out}"
    ), PREVIOUS_JSON),
    Writer("bench sim", False, "sim.json", _template(
        "bench sim --suite {suite2} --budget 1 --out {out}"
    ), partial_results, 90),
    Writer("bench sets", True, "sets", _template(
        "bench sets --scores {scores} --per-tool 1 --out {out}"
    ), _inside("flip/flip_00.json", b'{"previous": true}\n')),
    Writer("features", False, "esf.csv", _template(
        "features --clouds {clouds} --out {out}"
    ), _text(b"Name,previous\n")),
    Writer("score", True, "scores", _template(
        "score --clouds {scans} --spectra {scans}/scio_sample.csv --out {out}"
    ), _inside("shape.csv", b"obj,previous\n"), 90),
    Writer("tree --out", False, "tree.txt", _template(
        "tree cooking-flip-eggs --out {out}"
    ), _text(b"previous\n")),
    Writer("snapshot", False, "snap.png", _template(
        "snapshot cooking-flip-eggs --out {out}"
    ), _text(b"previous\n")),
    Writer("suite build", True, "built", _template(
        "suite build --suite paper-sim --tools hit --per-tool 1 --max-attempts 1 --out {out}"
    ), _built_suite, 120),
    Writer("suite faults", True, "faults", _template(
        "suite faults --from {suite1} --out {out}"
    ), _inside("manifest.json", b'{"previous": true}\n'), 90),
    Writer("suite verify", False, "verify.json", _template(
        "suite verify {suite1} --out {out}"
    ), PREVIOUS_JSON, 90),
    Writer("report", False, "report.md", _template(
        "report {results} --out {out}"
    ), _text(b"previous\n")),
    Writer("run --trace", False, "trace.jsonl", _template(
        "run cooking-flip-eggs --budget 1 --trace {out}"
    ), PREVIOUS_JSON, 90),
)  # fmt: skip
"""Every command that writes a file or a folder."""


def _case(
    writer: Writer,
    folder: Path,
    argv: list[str],
    mention: str,
    checks: tuple[Check, ...],
    cleanup: tuple[Callable[[], None], ...] = (),
    before_work: bool = True,
) -> Case:
    """Return ``writer``'s case: exit 2, one line naming ``mention``, then ``checks``.

    Only a full disk may be found at the first write; every other unwritable output is
    refused before any work (``before_work``).
    """
    return Case(
        argv=tuple(argv),
        cwd=folder,
        expected=(EXIT_BAD_INPUT,),
        mention=(mention,),
        before_work=before_work,
        timeout_s=writer.timeout_s,
        checks=checks,
        cleanup=cleanup,
    )


def _mounted(folder: Path, prepare: Callable[[], None]) -> None:
    """Mount a small tmpfs on ``folder`` and run ``prepare``; unmount again if it fails."""
    mount_tmpfs(folder, 2048)
    try:
        prepare()
    except BaseException:
        unmount(folder)
        raise


def _read_only(writer: Writer, fx: Fixtures, folder: Path) -> Case:
    """A read-only folder: the output in it (or, for a folder output, the folder itself)."""
    ro = folder / "readonly"
    out = ro if writer.folder else ro / writer.out_name
    argv = writer.argv(fx, out)  # fixtures first, before anything is mounted

    def prepare() -> None:
        if writer.folder:
            writer.previous(fx, ro)
        remount_read_only(ro)

    _mounted(ro, prepare)
    return _case(writer, folder, argv, out.name, (check_no_temp_files(ro),), (lambda: unmount(ro),))


def _out_is_wrong_kind(writer: Writer, fx: Fixtures, folder: Path) -> Case:
    """``--out`` is a folder where a file is meant, or a file where a folder is meant."""
    out = folder / writer.out_name
    if writer.folder:
        out.write_bytes(b"a file, not a folder\n")
    else:
        out.mkdir()
        (out / "kept.txt").write_bytes(b"kept\n")
    checks = (check_unchanged(out), check_no_temp_files(folder))
    return _case(writer, folder, writer.argv(fx, out), out.name, checks)


def _under_a_file(writer: Writer, fx: Fixtures, folder: Path) -> Case:
    """The output's path goes through a file."""
    blocker = folder / "afile"
    blocker.write_bytes(b"a file\n")
    out = blocker / writer.out_name
    checks = (check_unchanged(blocker), check_no_temp_files(folder))
    return _case(writer, folder, writer.argv(fx, out), blocker.name, checks)


def _full_disk(writer: Writer, fx: Fixtures, folder: Path) -> Case:
    """A full disk holding the previous output: it must be kept, no temporary file left.

    The error must name a path on the full disk: the output itself, or a file the command
    writes beside it first (``report`` writes its plots before the report).
    """
    full = folder / "fulldisk"
    out = full / writer.out_name
    argv = writer.argv(fx, out)  # fixtures first, before anything is mounted
    kept: list[Check] = []

    def prepare() -> None:
        writer.previous(fx, out)
        kept.append(check_unchanged(out))
        fill(full)

    _mounted(full, prepare)
    checks = (kept[0], check_no_temp_files(full))
    return _case(writer, folder, argv, f"{full.name}/", checks, (lambda: unmount(full),), False)


SITUATIONS: dict[str, Callable[[Writer, Fixtures, Path], Case]] = {
    "read-only folder": _read_only,
    "out is the wrong kind": _out_is_wrong_kind,
    "path under a file": _under_a_file,
    "full disk": _full_disk,
}
"""The four unwritable outputs, each a case builder."""


def output_case(writer: Writer, situation: str) -> Callable[[Fixtures, Path], Case]:
    """Return the builder of ``writer``'s case in ``situation``."""
    return lambda fx, folder: SITUATIONS[situation](writer, fx, folder)
