"""What a results file belongs to, and the check that a rerun resumes the same run.

``bench sim`` and ``bench real`` write an ``identity`` block into their results file: the inputs
by content (the suite's manifest and scene files; the scene sets, PDDL task files and score
tables; the perception models' manifest), the options that change a case's record (configs,
budget, escalation, seeds) and the code version. A rerun with the same ``--out`` resumes only
from a file whose identity equals its own and whose cases all pass the case-record schema and
belong to the run; anything else is refused with one line saying what differs, before any case
runs (``--restart`` starts a fresh file instead). :class:`RunIdentity` is the block as one typed
value, and :func:`resume_cases` is the one reader of a results file for a resume.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import subprocess
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.bench_sim import SuiteListing, SuiteScene
from toolsmith.executive.lab.suite_manifest import MANIFEST_FILE as SUITE_MANIFEST
from toolsmith.perception.model_folder import MANIFEST_FILE as MODELS_MANIFEST
from toolsmith.planner.benchmark import BenchmarkOptions, task_files
from toolsmith.planner.case_record import CaseRecord, CaseRecordError, read_cases
from toolsmith.planner.scene_sets import SceneSet
from toolsmith.planner.score_table import TableScoreSource
from toolsmith.worlds.errors import FileAccessError
from toolsmith.worlds.files import read_text, reason

IDENTITY_FORMAT = "toolsmith-results-identity/1"
"""The identity block's ``format`` field."""

RESTART = "give --restart to start over"
"""How every refusal ends."""

OptionValue = str | int | float | bool | tuple[str, ...] | None
"""An identity option: a config list, the budget, a flag, a seed, a limit."""

_KINDS: dict[str, tuple[str, str | None]] = {
    "suite": ("suite", "scenes"),
    "sets": ("scene sets", "sets"),
    "pddl": ("PDDL tasks", "files"),
    "scores": ("score tables", "tables"),
    "models": ("models", None),
}
"""Input role -> (what it is, what its count counts), for messages."""


@dataclass(frozen=True)
class InputIdentity:
    """One input of a run, by content.

    Attributes:
        role: Which input (a key of ``_KINDS``: ``suite``, ``sets``, ``pddl``, ``scores``,
            ``models``).
        name: Its name for people (the suite's name, or the path).
        path: Where it was read, as given (shown, not compared: a moved folder is the same).
        sha256: Hex SHA-256 of its content (compared).
        count: Scenes, sets or files it holds (shown).
    """

    role: str
    name: str
    path: str
    sha256: str
    count: int

    def __post_init__(self) -> None:
        """Check the role.

        Raises:
            ValueError: An unknown role.
        """
        if self.role not in _KINDS:
            raise ValueError(f"role: expected one of {', '.join(_KINDS)}, got {self.role!r}")

    def describe(self) -> str:
        """Return the input in words: ``suite tiny (suites/tiny, sha256 3f2a01bc, 2 scenes)``."""
        kind, unit = _KINDS[self.role]
        named = f" {self.name}" if self.name != self.path else ""
        counted = f", {self.count} {unit}" if unit else ""
        return f"{kind}{named} ({self.path}, sha256 {self.sha256[:8]}{counted})"


@dataclass(frozen=True)
class CodeVersion:
    """The code that wrote a results file.

    Attributes:
        version: ``toolsmith.__version__`` (the installed distribution's version).
        commit: The git commit of the source tree, or None outside a git checkout.
    """

    version: str
    commit: str | None

    def describe(self) -> str:
        """Return ``toolsmith 0.1.0 (commit 1a2b3c4d)``, its uncommitted edits named, or less."""
        if not self.commit:
            return f"toolsmith {self.version}"
        commit, _, edits = self.commit.partition("+dirty.")
        more = f" with uncommitted edits {edits}" if edits else ""
        return f"toolsmith {self.version} (commit {commit[:8]}{more})"


@dataclass(frozen=True)
class RunIdentity:
    """What a results file belongs to.

    Attributes:
        command: ``bench sim`` or ``bench real``.
        inputs: The inputs by content, in the order they are compared.
        options: The options that change a record, as (name, value), in the order compared.
        code: The code version.
    """

    command: str
    inputs: tuple[InputIdentity, ...]
    options: tuple[tuple[str, OptionValue], ...]
    code: CodeVersion

    def to_json(self) -> dict[str, object]:
        """Return the block as the results file stores it."""
        return {
            "format": IDENTITY_FORMAT,
            "command": self.command,
            "inputs": [
                {
                    "role": i.role,
                    "name": i.name,
                    "path": i.path,
                    "sha256": i.sha256,
                    "count": i.count,
                }
                for i in self.inputs
            ],
            "options": {k: list(v) if isinstance(v, tuple) else v for k, v in self.options},
            "code": {"version": self.code.version, "commit": self.code.commit},
        }

    @classmethod
    def from_json(cls, data: object, where: str) -> RunIdentity:
        """Read a stored block; ``where`` (``--out: FILE: identity``) starts every message.

        Raises:
            ExecutiveError: Not this format, or a field missing or of the wrong type.
        """
        block = _object(data, where)
        if block.get("format") != IDENTITY_FORMAT:
            raise ExecutiveError(
                f"{where}: format: expected {IDENTITY_FORMAT!r}, "
                f"got {block.get('format')!r}; {RESTART}"
            )
        inputs = block.get("inputs")
        if not isinstance(inputs, list):
            raise ExecutiveError(f"{where}: inputs: expected a list; {RESTART}")
        options = _object(block.get("options"), f"{where}: options")
        code = _object(block.get("code"), f"{where}: code")
        commit = code.get("commit")
        return cls(
            _string(block, "command", where),
            tuple(_input(raw, f"{where}: inputs[{i}]") for i, raw in enumerate(inputs)),
            tuple((k, _option(v, f"{where}: options: {k}")) for k, v in options.items()),
            CodeVersion(
                _string(code, "version", f"{where}: code"),
                _string(code, "commit", f"{where}: code") if commit is not None else None,
            ),
        )

    def difference(self, new: RunIdentity) -> str | None:
        """Return what differs from ``new`` (the run asked for), in words, or None.

        The command, then the options, then the inputs, then the code: the first difference.
        """
        if self.command != new.command:
            return f"holds a {self.command} run, not {new.command}"
        old_options = dict(self.options)
        for key, value in new.options:
            if key not in old_options or old_options[key] != value:
                old = _shown(old_options[key]) if key in old_options else "none"
                return f"belongs to a run with {key} {old}, not {_shown(value)}"
        old_inputs = {i.role: i for i in self.inputs}
        for wanted in new.inputs:
            stored = old_inputs.get(wanted.role)
            if stored is None or stored.sha256 != wanted.sha256:
                was = stored.describe() if stored else f"no {_KINDS[wanted.role][0]}"
                return f"belongs to {was}, not to {wanted.describe()}"
        if self.code != new.code:
            return f"was written by {self.code.describe()}, not by this {new.code.describe()}"
        return None


def resume_cases(
    out: Path,
    identity: RunIdentity,
    expected: Iterable[tuple[str, str]],
    simulated: bool,
) -> tuple[CaseRecord, ...]:
    """Return the cases a results file holds for a resume, after checking it belongs to the run.

    Nothing is written: a refused file stays as it was.

    Args:
        out: The results file (``--out``); none there: nothing to resume.
        identity: The run's identity.
        expected: The run's (case, config) pairs (a pair twice where two scene sets share a name).
        simulated: Whether the cases are ``bench sim`` ones (else ``bench real``).

    Returns:
        The stored case records, as stored.

    Raises:
        ExecutiveError: One line: the file is not a results file, was written without an
            identity (an older toolsmith), belongs to another run (what differs said), or holds
            a case that fails the schema (index and field named) or is not in the run.
        FileAccessError: The file cannot be read or is not UTF-8.
    """
    if not out.exists():
        return ()
    where = f"--out {out}"
    try:
        data = json.loads(read_text(out, where))
    except RecursionError:
        raise ExecutiveError(f"{out}: nested too deeply to read as JSON") from None
    except json.JSONDecodeError as exc:
        raise ExecutiveError(
            f"{where}: cannot resume, not a results file "
            f"(line {exc.lineno} column {exc.colno}: {exc.msg}); {RESTART}"
        ) from None
    if not isinstance(data, dict) or not isinstance(data.get("cases"), list):
        raise ExecutiveError(
            f"{where}: cannot resume, not a results file "
            f"(expected an object with 'cases'); {RESTART}"
        )
    if "identity" not in data:
        raise ExecutiveError(
            f"{where} was written by an older toolsmith, without a record of "
            f"what it belongs to (no 'identity'); {RESTART}"
        )
    stored = RunIdentity.from_json(data["identity"], f"{where}: identity")
    differs = stored.difference(identity)
    if differs is not None:
        raise ExecutiveError(f"{where} {differs}; {RESTART}")
    try:
        cases = read_cases(data["cases"], str(out), simulated)
    except CaseRecordError as exc:
        raise ExecutiveError(f"--out: {exc}; cannot resume, {RESTART}") from None
    _check_belong(cases, Counter(expected), str(out))
    return cases


def _check_belong(cases: Sequence[CaseRecord], left: Counter[tuple[str, str]], where: str) -> None:
    """Refuse a stored case that is not one of the run's pairs (or is one more time than it is)."""
    for i, case in enumerate(cases):
        key = (case.case, case.config)
        if left[key] <= 0:
            again = "again " if key in left else ""
            raise ExecutiveError(
                f"--out: {where}: cases[{i}]: case {case.case!r} under config "
                f"{case.config!r} is {again}not in this run; {RESTART}"
            )
        left[key] -= 1


def content_sha256(files: Iterable[tuple[str, Path]], head: bytes = b"") -> str:
    """Return the SHA-256 of ``head`` and each (name, file) pair's name and content, in order.

    Raises:
        FileAccessError: A file cannot be read.
    """
    digest = hashlib.sha256(head)
    for name, path in files:
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise FileAccessError(f"{path}: cannot read: {reason(exc)}") from None
        digest.update(f"\0{name}\0{len(data)}\0".encode())
        digest.update(data)
    return digest.hexdigest()


def json_sha256(path: Path) -> str:
    """Return the SHA-256 of a JSON file's content (parsed, so layout and a BOM do not count).

    Raises:
        ExecutiveError: Not JSON.
        FileAccessError: Unreadable or not UTF-8.
    """
    try:
        data = json.loads(read_text(path))
    except RecursionError:
        raise ExecutiveError(f"{path}: nested too deeply to read as JSON") from None
    except json.JSONDecodeError as exc:
        raise ExecutiveError(f"{path}: not JSON: {exc}") from None
    canonical = json.dumps(data, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


def suite_input(listing: SuiteListing) -> InputIdentity:
    """Return a suite folder's identity: its manifest's content and its listed scenes' content.

    JSON is compared as parsed (:func:`json_sha256`), so a file saved with another layout is
    the same suite; the folder's path is shown, not compared.

    Raises:
        ExecutiveError: The manifest or a scenario is not JSON.
        FileAccessError: A file cannot be read.
    """
    lines = [json_sha256(listing.folder / SUITE_MANIFEST)]
    lines += [f"{s.name}\0{json_sha256(s.file)}" for s in sorted(listing.scenes, key=_name)]
    sha = hashlib.sha256("\n".join(lines).encode("utf-8")).hexdigest()
    return InputIdentity("suite", listing.suite, str(listing.folder), sha, len(listing.scenes))


def _name(scene: SuiteScene) -> str:
    """Sort key: a scene's name."""
    return scene.name


def models_input(models: Path) -> InputIdentity:
    """Return a perception model folder's identity: its manifest's content.

    Raises:
        ExecutiveError: The manifest is not JSON.
        FileAccessError: It cannot be read.
    """
    sha = json_sha256(models / MODELS_MANIFEST)
    return InputIdentity("models", str(models), str(models), sha, 1)


def scene_set_inputs(
    scenes: Sequence[SceneSet], options: BenchmarkOptions, sets: Path
) -> tuple[InputIdentity, ...]:
    """Return ``bench real``'s inputs: the scene sets, the PDDL task files used, the score tables.

    Raises:
        PlannerError: A task file or score table is missing or malformed.
        FileAccessError: A file cannot be read.
    """
    TableScoreSource(options.scores)  # malformed tables fail as the benchmark says it
    manifests = sorted((_relative(Path(s.source), sets), Path(s.source)) for s in scenes)
    used = {f for s in scenes for f in task_files(options.pddl_root, s.domain, s.tool)}
    tasks = sorted((_relative(f, options.pddl_root), f) for f in used)
    tables = [(f.name, f) for f in sorted(options.scores.glob("*.csv"))]
    return (
        InputIdentity("sets", str(sets), str(sets), content_sha256(manifests), len(manifests)),
        InputIdentity(
            "pddl",
            str(options.pddl_root),
            str(options.pddl_root),
            content_sha256(tasks),
            len(tasks),
        ),
        InputIdentity(
            "scores", str(options.scores), str(options.scores), content_sha256(tables), len(tables)
        ),
    )


def _relative(path: Path, root: Path) -> str:
    """Return ``path`` relative to ``root`` where it is under it (else as it is)."""
    try:
        return path.relative_to(root).as_posix()
    except ValueError:
        return path.as_posix()


@functools.cache
def code_version() -> CodeVersion:
    """Return the running code's version: the distribution's, and the git commit if any.

    The version is what ``toolsmith.__version__`` holds (read the same way: the lab may not
    import the namespace root). The commit is asked of git only where the source tree is a
    checkout; no git, or any git failure, gives None.
    """
    try:
        installed = version("toolsmith")
    except PackageNotFoundError:  # a source tree that was never installed
        installed = "0+unknown"
    return CodeVersion(installed, _git_commit(Path(__file__).resolve().parents[2]))


CODE_PATHS = ("toolsmith", "planner", "perception", "manipulation", "worlds", "executive",
              "pyproject.toml", "constraints.txt")  # fmt: skip
"""What the code version's uncommitted edits are looked for in (not results, docs or tests)."""

_PLAIN_DIFF = ("-c", "core.quotepath=off", "-c", "diff.noprefix=false", "-c", "diff.renames=false",
               "-c", "diff.algorithm=myers", "-c", "diff.mnemonicprefix=false")  # fmt: skip
"""git settings pinned so that the same edits give the same diff under anyone's git config."""


def _git_commit(root: Path) -> str | None:
    """Return ``git rev-parse HEAD`` of the checkout at ``root``, or None.

    A checkout whose code (:data:`CODE_PATHS`) differs from that commit, in tracked files or by
    files git does not track yet, gets ``+dirty.<digest>`` after it, the digest being of those
    edits: the same edits give the same version, other edits (or none) another, so a resume does
    not mix records of code that differs. Results files, docs and tests are left out, so a run
    interrupted while writing a tracked results file still resumes.
    """
    if not (root / ".git").exists():
        return None
    commit = _git(root, "rev-parse", "HEAD")
    if not commit:
        return None
    commit_text = commit.decode("utf-8", errors="replace").strip()
    diff = _git(root, *_PLAIN_DIFF, "diff", "HEAD", "--no-color", "--no-ext-diff",
                "--no-textconv", "--binary", "--", *CODE_PATHS)  # fmt: skip
    others = _git(root, "ls-files", "-z", "--others", "--exclude-standard", "--", *CODE_PATHS)
    if diff is None or others is None:
        return None
    if not diff and not others:
        return commit_text
    digest = hashlib.sha256(diff)
    for name in sorted(n for n in others.split(b"\0") if n):
        digest.update(b"\0" + name + b"\0")
        with contextlib.suppress(OSError):  # gone since git listed it
            digest.update(hashlib.sha256((root / os.fsdecode(name)).read_bytes()).digest())
    return f"{commit_text}+dirty.{digest.hexdigest()[:12]}"


def _git(root: Path, *command: str) -> bytes | None:
    """Return the output of ``git -C root <command>`` as bytes, or None when git fails."""
    try:
        done = subprocess.run(
            ["git", "-C", str(root), *command], capture_output=True, timeout=10, check=False
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout if done.returncode == 0 else None


def _shown(value: OptionValue) -> str:
    """Return an option value as a message shows it (a list as ``fs+h,ucs``)."""
    if isinstance(value, tuple):
        return ",".join(value) or "(none)"
    return "none" if value is None else str(value)


def _object(data: object, where: str) -> Mapping[str, object]:
    """Return ``data`` as a JSON object or refuse naming ``where``."""
    if not isinstance(data, dict):
        raise ExecutiveError(f"{where}: expected an object, got {data!r:.60}; {RESTART}")
    return data


def _string(data: Mapping[str, object], key: str, where: str) -> str:
    """Return a string field or refuse naming it."""
    value = data.get(key)
    if not isinstance(value, str):
        raise ExecutiveError(f"{where}: {key}: expected a string, got {value!r:.60}; {RESTART}")
    return value


def _input(raw: object, where: str) -> InputIdentity:
    """Read one stored input."""
    data = _object(raw, where)
    count = data.get("count")
    if not isinstance(count, int) or isinstance(count, bool):
        raise ExecutiveError(f"{where}: count: expected an integer, got {count!r:.60}; {RESTART}")
    role = _string(data, "role", where)
    if role not in _KINDS:
        raise ExecutiveError(f"{where}: role: unknown {role!r}; {RESTART}")
    return InputIdentity(
        role,
        _string(data, "name", where),
        _string(data, "path", where),
        _string(data, "sha256", where),
        count,
    )


def _option(value: object, where: str) -> OptionValue:
    """Read one stored option (a list of names becomes a tuple)."""
    if isinstance(value, list) and all(isinstance(v, str) for v in value):
        return tuple(value)
    if value is None or isinstance(value, str | int | float | bool):
        return value
    raise ExecutiveError(
        f"{where}: expected a value or a list of names, got {value!r:.60}; {RESTART}"
    )
