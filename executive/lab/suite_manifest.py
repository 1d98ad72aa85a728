"""The suite manifest: ``manifest.json`` of a suite folder, read and written as one typed value.

A suite folder (``toolsmith suite build``, ``suite faults``) holds its scenes' scenario and
verification files and a manifest listing every scene with its outcome. :class:`SuiteManifest`
is the one reader and writer of that file: the builder, the fault injector and the re-verifier
write it, ``bench sim`` and the benchmarks read it. Fields absent from a file stay absent when it
is written back, and keys are written in the order the builders always wrote them, so a shipped
manifest read and written again is byte-identical.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.json_files import read_json_if_any, write_json_atomic
from toolsmith.worlds.errors import FileAccessError
from toolsmith.worlds.files import decode_text
from toolsmith.worlds.object_spec import FAMILIES
from toolsmith.worlds.scenario import Construction, SensorFaults

MANIFEST_FILE = "manifest.json"
"""The manifest's name inside a suite folder."""


@dataclass(frozen=True)
class SceneObject:
    """One object of a scene and who made it.

    Attributes:
        name: Its catalogue name.
        family: ``catalogue``, ``ycb`` or ``pybullet_data``.
    """

    name: str
    family: str

    def __post_init__(self) -> None:
        """Check the family.

        Raises:
            ValueError: A family that is not ``catalogue``, ``ycb`` or ``pybullet_data``.
        """
        if self.family not in FAMILIES:
            raise ValueError(f"family: expected one of {', '.join(FAMILIES)}, got {self.family!r}")

    def to_json(self) -> dict[str, str]:
        """Return ``{"name", "family"}``."""
        return {"name": self.name, "family": self.family}


@dataclass(frozen=True)
class WorkingPair:
    """A construction physics found working in a scene.

    Attributes:
        tool: The tool it was built and used as.
        action_part: The part that does the work.
        handle: The part the arm holds.
        success_rate: Successes over the scene's perturbed copies.
    """

    tool: str
    action_part: str
    handle: str
    success_rate: float

    def __post_init__(self) -> None:
        """Check the rate.

        Raises:
            ValueError: A rate outside [0, 1].
        """
        if not (math.isfinite(self.success_rate) and 0.0 <= self.success_rate <= 1.0):
            raise ValueError(f"success_rate: expected a number in [0, 1], got {self.success_rate}")

    @property
    def construction(self) -> Construction:
        """The pair as a construction for its tool."""
        return Construction(self.action_part, self.handle, self.tool)

    def to_json(self) -> dict[str, Any]:
        """Return ``{"tool", "action_part", "handle", "success_rate"}``."""
        return {"tool": self.tool, "action_part": self.action_part, "handle": self.handle,
                "success_rate": self.success_rate}  # fmt: skip


@dataclass(frozen=True)
class SceneEntry:
    """One scene of a suite manifest.

    Kinds written: a scene whose truth physics found (``suite build``, with ``objects``,
    ``working_pairs`` and ``copies``), a scene no draw was accepted for, a *faulted* scene
    (``suite faults``, with ``source_scenario`` and ``faults``), and in manifests of the retired
    fixed-pair suites a *designated* scene (with ``truth``). Optional fields are None (or False)
    when absent.

    Attributes:
        scenario: The scenario's name.
        tool: The tool the scene is drawn for (paper-sim: hit, ...; adapt-sim: its task, e.g.
            fasten, whose working pairs name the tools); a retired suite's designated tool.
        file: Its scenario JSON, relative to the folder (or absolute).
        verification: Its verification JSON, relative to the folder.
        task: The task's tool-use action where two tools achieve it (adaptability suites).
        accepted: Whether the scene is in the suite.
        reason: Why a faulted scene was accepted or not, for people.
        source_scenario: The scene a faulted scene copies.
        faults: The faults injected into a faulted scene.
        truth: A retired fixed-pair suite's designated pair, with its tool.
        objects: The scene's objects and their families.
        working_pairs: Every construction that works (truth by physics), best rate first.
        copies: The scene's perturbed copies (scenario files relative to the folder).
        pairs_tried: Pairs the verification ran.
        candidates_tried: Fault candidates checked (faulted scenes).
        attempts: Draws made until the scene was accepted or given up.
        seconds: Wall-clock time of the verification (s).
        scene_seconds: Wall-clock time of every draw of the scene (s).
        resumed: Whether the build found the scene already written.
        stale: Whether ``suite verify --update`` no longer accepts it.
    """

    scenario: str
    tool: str | None = None
    file: str | None = None
    verification: str | None = None
    task: str | None = None
    accepted: bool = False
    reason: str | None = None
    source_scenario: str | None = None
    faults: SensorFaults | None = None
    truth: Construction | None = None
    objects: tuple[SceneObject, ...] | None = None
    working_pairs: tuple[WorkingPair, ...] | None = None
    copies: tuple[str, ...] | None = None
    pairs_tried: int | None = None
    candidates_tried: int | None = None
    attempts: int | None = None
    seconds: float | None = None
    scene_seconds: float | None = None
    resumed: bool | None = None
    stale: bool = False

    def __post_init__(self) -> None:
        """Check names and counts.

        Raises:
            ValueError: Naming the field.
        """
        if not self.scenario:
            raise ValueError("scenario: expected a non-empty string")
        for name in ("pairs_tried", "candidates_tried", "attempts"):
            value = getattr(self, name)
            if value is not None and value < 0:
                raise ValueError(f"{name}: expected >= 0, got {value}")
        for name in ("seconds", "scene_seconds"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name}: expected a finite number >= 0, got {value}")

    def _order(self) -> tuple[str, ...]:
        """The keys in the order the entry's builder writes them."""
        head = ("scenario", "tool", "file", "verification", "task", "accepted")
        if self.source_scenario is not None:
            tail: tuple[str, ...] = ("reason", "source_scenario", "faults", "truth", "objects",
                                     "working_pairs", "copies", "pairs_tried",
                                     "candidates_tried", "seconds")  # fmt: skip
        elif self.working_pairs is not None:
            tail = ("objects", "working_pairs", "copies", "pairs_tried", "attempts", "seconds",
                    "scene_seconds", "resumed")  # fmt: skip
        elif self.truth is not None:
            tail = ("truth", "pairs_tried", "attempts", "seconds", "scene_seconds", "resumed")
        else:
            tail = ("attempts", "seconds", "resumed", "scene_seconds")
        rest = [f.name for f in dataclasses.fields(self) if f.name not in head + tail]
        return (*head, *tail, *(n for n in rest if n != "stale"), "stale")

    def to_json(self) -> dict[str, Any]:
        """Return the entry as written to the manifest (absent fields left out)."""
        out: dict[str, Any] = {}
        for name in self._order():
            value = getattr(self, name)
            if value is None or (name == "stale" and not value):
                continue
            if isinstance(value, SensorFaults):
                value = value.to_json()
            elif isinstance(value, Construction):
                value = _truth_json(value)
            elif name in ("objects", "working_pairs"):
                value = [item.to_json() for item in value]
            elif name == "copies":
                value = list(value)
            out[name] = value
        return out

    @classmethod
    def from_json(cls, data: object, where: str) -> SceneEntry:
        """Read one entry; ``where`` (``FILE: scenes[3]``) starts every message.

        Raises:
            ExecutiveError: A missing or mistyped field, naming it.
        """
        fields = _Fields(data, where, {f.name for f in dataclasses.fields(cls)})
        try:
            return cls(
                scenario=fields.string("scenario", required=True) or "",
                tool=fields.string("tool"),
                file=fields.string("file"),
                verification=fields.string("verification"),
                task=fields.string("task"),
                accepted=bool(fields.boolean("accepted")),
                reason=fields.string("reason"),
                source_scenario=fields.string("source_scenario"),
                faults=fields.faults("faults"),
                truth=fields.truth("truth"),
                objects=fields.scene_objects("objects"),
                working_pairs=fields.working_pairs("working_pairs"),
                copies=fields.names("copies"),
                pairs_tried=fields.integer("pairs_tried"),
                candidates_tried=fields.integer("candidates_tried"),
                attempts=fields.integer("attempts"),
                seconds=fields.number("seconds"),
                scene_seconds=fields.number("scene_seconds"),
                resumed=fields.boolean("resumed"),
                stale=bool(fields.boolean("stale")),
            )
        except ValueError as exc:
            raise ExecutiveError(f"{where}.{exc}") from None


@dataclass(frozen=True)
class SuiteManifest:
    """A suite folder's manifest.

    Attributes:
        scenes: Every scene built, accepted or not, in build order.
        suite: The suite's name (None in hand-written manifests: the folder's name stands).
        source: The folder a fault suite was copied from.
        source_suite: That folder's suite name.
        seed: The suite seed.
        tools: The tools (or adaptability tasks) built.
        per_tool: Scenes per tool.
        objects: Objects per scene.
        accepted: The number of accepted scenes, when recorded.
        seconds: Wall-clock time of the build (s).
    """

    scenes: tuple[SceneEntry, ...]
    suite: str | None = None
    source: str | None = None
    source_suite: str | None = None
    seed: int | None = None
    tools: tuple[str, ...] | None = None
    per_tool: int | None = None
    objects: int | None = None
    accepted: int | None = None
    seconds: float | None = None

    def __post_init__(self) -> None:
        """Check distinct scene names and the accepted count.

        Raises:
            ValueError: Naming the field.
        """
        names = [s.scenario for s in self.scenes]
        for i, name in enumerate(names):
            if name in names[:i]:
                raise ValueError(f"scenes[{i}].scenario: {name!r} appears twice")
        if self.accepted is not None and self.accepted != self.accepted_count:
            raise ValueError(
                f"accepted: expected {self.accepted_count} (the accepted scenes), "
                f"got {self.accepted}"
            )

    @property
    def accepted_count(self) -> int:
        """How many scenes are accepted."""
        return sum(1 for s in self.scenes if s.accepted)

    def accepted_scenes(self) -> Iterator[tuple[int, SceneEntry]]:
        """Yield (index in ``scenes``, entry) of every accepted scene, in order."""
        for i, scene in enumerate(self.scenes):
            if scene.accepted:
                yield i, scene

    def name_or(self, folder: Path) -> str:
        """Return the suite's name, or the folder's name when the manifest names none."""
        return self.suite if self.suite is not None else folder.name

    def marked_stale(self, scenario: str) -> SuiteManifest:
        """Return the manifest with scene ``scenario`` not accepted (stale), recounted."""
        scenes = tuple(
            dataclasses.replace(s, accepted=False, stale=True) if s.scenario == scenario else s
            for s in self.scenes
        )
        return dataclasses.replace(self, scenes=scenes, accepted=None).counted()

    def with_working_pairs(
        self, scenario: str, working: tuple[WorkingPair, ...], pairs_tried: int
    ) -> SuiteManifest:
        """Return the manifest with scene ``scenario``'s truth replaced (``suite verify``)."""
        scenes = tuple(
            dataclasses.replace(s, working_pairs=working, pairs_tried=pairs_tried)
            if s.scenario == scenario and s.working_pairs is not None
            else s
            for s in self.scenes
        )
        return dataclasses.replace(self, scenes=scenes)

    def counted(self) -> SuiteManifest:
        """Return the manifest with ``accepted`` set to the accepted scenes' count."""
        return dataclasses.replace(self, accepted=self.accepted_count)

    def to_json(self) -> dict[str, Any]:
        """Return the manifest document (absent fields left out)."""
        out: dict[str, Any] = {}
        for name in ("suite", "source", "source_suite", "seed", "tools", "per_tool", "objects"):
            value = getattr(self, name)
            if value is not None:
                out[name] = list(value) if isinstance(value, tuple) else value
        out["scenes"] = [s.to_json() for s in self.scenes]
        for name in ("accepted", "seconds"):
            if getattr(self, name) is not None:
                out[name] = getattr(self, name)
        return out

    @classmethod
    def from_json(cls, data: object, where: str) -> SuiteManifest:
        """Read a manifest document; ``where`` (the file) starts every message.

        Raises:
            ExecutiveError: A missing or mistyped field, naming it.
        """
        fields = _Fields(data, where, {f.name for f in dataclasses.fields(cls)}, top=True)
        scenes = fields.get("scenes")
        if not isinstance(scenes, list):
            raise ExecutiveError(f"{where}: scenes: expected a list, got {scenes!r}")
        tools = fields.get("tools")
        if tools is not None and not (
            isinstance(tools, list) and all(isinstance(t, str) for t in tools)
        ):
            raise ExecutiveError(f"{where}: tools: expected a list of strings, got {tools!r}")
        entries = tuple(
            SceneEntry.from_json(e, f"{where}: scenes[{i}]") for i, e in enumerate(scenes)
        )
        try:
            return cls(
                scenes=entries,
                suite=fields.string("suite"),
                source=fields.string("source"),
                source_suite=fields.string("source_suite"),
                seed=fields.integer("seed"),
                tools=tuple(tools) if tools is not None else None,
                per_tool=fields.integer("per_tool"),
                objects=fields.integer("objects"),
                accepted=fields.integer("accepted"),
                seconds=fields.number("seconds"),
            )
        except ValueError as exc:
            raise ExecutiveError(f"{where}: {exc}") from None

    @classmethod
    def read(cls, path: Path) -> SuiteManifest:
        """Read the manifest file at ``path``.

        Raises:
            ExecutiveError: No such file, not JSON, or a bad field (``FILE: FIELD: why``).
        """
        try:
            text = decode_text(path.read_bytes(), str(path))
        except OSError as exc:
            raise ExecutiveError(f"{path}: cannot read: {exc.strerror}") from None
        except FileAccessError as exc:
            raise ExecutiveError(str(exc)) from None
        try:
            data = json.loads(text)
        except RecursionError:
            raise ExecutiveError(f"{path}: nested too deeply to read as JSON") from None
        except json.JSONDecodeError as exc:
            raise ExecutiveError(f"{path}: not JSON: {exc}") from None
        return cls.from_json(data, str(path))

    def write(self, path: Path) -> None:
        """Write the manifest to ``path`` (atomically, as every suite file is written)."""
        write_json_atomic(path, self.to_json())


PARAMETERS_FILE = "parameters.json"
"""The frozen parameters' file inside a suite folder
(:mod:`~toolsmith.executive.lab.frozen_parameters`)."""

UPDATING = "updating"
"""The key ``suite verify --update --new-parameters`` sets in ``parameters.json`` (to when it
started) until every scene is verified under the new parameters: while set, the record names
code that did not yet write all of the suite's truth, and the suite is refused."""


def check_not_updating(folder: Path, option: str) -> None:
    """Refuse a suite whose ``--update --new-parameters`` did not finish.

    Raises:
        ExecutiveError: One line naming the folder, since when, and the command that finishes it.
    """
    path = folder / PARAMETERS_FILE
    held = read_json_if_any(path, option)
    if isinstance(held, dict) and held.get(UPDATING):
        raise ExecutiveError(
            f"{option}: {folder}: its verification under new parameters did not finish ({path} "
            f"records '{UPDATING}' since {held[UPDATING]}); run toolsmith suite verify {folder} "
            "--update --new-parameters again"
        )


def read_suite_folder(
    folder: Path,
    option: str,
    required: tuple[str, ...] = ("scenario", "tool", "file"),
    updating_allowed: bool = False,
) -> tuple[SuiteManifest, list[tuple[str, SceneEntry]]]:
    """Read a suite folder's manifest; return it and its accepted entries.

    Each entry comes with where it is, for messages (``--suite: FILE: scenes[i]``).

    Args:
        folder: The suite folder.
        option: The option that named it, at the start of every message (``--suite``).
        required: The entry fields every accepted entry must have.
        updating_allowed: Read a suite whose ``--update --new-parameters`` did not finish (only
            ``suite verify``, which finishes or inspects it, does).

    Raises:
        ExecutiveError: No folder or manifest, a malformed manifest or entry, or (unless
            ``updating_allowed``) an unfinished update (:func:`check_not_updating`).
    """
    if not updating_allowed:
        check_not_updating(folder, option)
    manifest_file = folder / MANIFEST_FILE
    if not manifest_file.is_file():
        raise ExecutiveError(
            f"{option}: {folder}: no {MANIFEST_FILE} (build one with `toolsmith suite build`)"
        )
    try:
        manifest = SuiteManifest.read(manifest_file)
    except ExecutiveError as exc:
        raise ExecutiveError(f"{option}: {exc}") from None
    accepted = []
    for i, entry in manifest.accepted_scenes():
        where = f"{option}: {manifest_file}: scenes[{i}]"
        for key in required:
            if getattr(entry, key) is None:
                raise ExecutiveError(f"{where}: {key}: missing required field")
        accepted.append((where, entry))
    return manifest, accepted


def check_suite_folder(
    folder: Path,
    suite: str,
    seed: int | None = None,
    source_suite: str | None = None,
    option: str = "--out",
) -> None:
    """Refuse to write suite ``suite`` into a folder whose manifest holds another suite.

    A folder without a manifest, or with the same suite's (the same seed and, for a fault
    suite, the same source suite), may be written: a build resumes there.

    Args:
        folder: The folder about to be written.
        suite: The suite's name (``paper-sim``, ``faults-sim``, ...).
        seed: The suite seed being built (None: not compared).
        source_suite: A fault suite's source suite (None: a built suite).
        option: The option that named the folder, at the start of the message.

    Raises:
        ExecutiveError: One line naming the suite the folder holds and the one asked for; or
            the folder's manifest is unreadable or malformed.
    """
    manifest_file = folder / MANIFEST_FILE
    if not manifest_file.is_file():
        _check_build_stamp(folder, suite, seed, option)
        return
    try:
        held = SuiteManifest.read(manifest_file)
    except ExecutiveError as exc:
        raise ExecutiveError(f"{option}: {exc}; give another {option} folder") from None
    name = held.name_or(folder)
    if name != suite or held.source_suite != source_suite:
        was = f"suite {name}" + (f" (from {held.source_suite})" if held.source_suite else "")
        asked = suite + (f" (from {source_suite})" if source_suite else "")
        differs = f"holds {was}, not {asked}"
    elif seed is not None and held.seed is not None and held.seed != seed:
        differs = f"holds suite {name} built with seed {held.seed}, not {seed}"
    else:
        return
    raise ExecutiveError(f"{option}: {folder} {differs} (see {manifest_file}); "
                         f"give another {option} folder")  # fmt: skip


BUILD_STAMP = ".build.json"
"""What an unfinished build is building (suite, seed), until its manifest is written."""


def write_build_stamp(folder: Path, suite: str, seed: int) -> None:
    """Record in ``folder`` that suite ``suite`` with ``seed`` is being built there.

    A build stopped before its manifest leaves scenes of that seed only; the stamp lets
    :func:`check_suite_folder` refuse a resume with another suite or seed.
    """
    write_json_atomic(folder / BUILD_STAMP, {"suite": suite, "seed": seed})


def _check_build_stamp(folder: Path, suite: str, seed: int | None, option: str) -> None:
    """Refuse an unfinished build's folder when its stamp names another suite or seed."""
    stamp = folder / BUILD_STAMP
    data = read_json_if_any(stamp, option)
    if data is None:
        return
    held_suite = data.get("suite") if isinstance(data, dict) else None
    held_seed = data.get("seed") if isinstance(data, dict) else None
    if held_suite != suite or (seed is not None and held_seed != seed):
        raise ExecutiveError(
            f"{option}: {folder} holds an unfinished build of suite {held_suite} with seed "
            f"{held_seed}, not {suite} with seed {seed} (see {stamp}); resume it with those, "
            f"or give another {option} folder"
        )


def _truth_json(truth: Construction) -> dict[str, str]:
    """Return a designated pair as written (``tool`` left out when None)."""
    out = {"action_part": truth.action_part, "handle": truth.handle}
    if truth.tool is not None:
        out["tool"] = truth.tool
    return out


class _Fields:
    """Typed access to one JSON object's optional fields, errors naming the file and field."""

    def __init__(self, data: object, where: str, allowed: set[str], top: bool = False) -> None:
        """Check that ``data`` is an object with only ``allowed`` keys.

        Raises:
            ExecutiveError: Not an object, or an unknown key.
        """
        self._where, self._top = where, top
        if not isinstance(data, dict):
            raise ExecutiveError(f"{where}: expected an object, got {_short(data)}")
        self._data: Mapping[str, object] = data
        for key in data:
            if key not in allowed:
                known = ", ".join(sorted(allowed))
                raise self._error(key, f"unknown field (allowed: {known})")

    def _error(self, key: str, message: str) -> ExecutiveError:
        """Return ``WHERE: key: message`` (``WHERE.key`` inside a scene)."""
        joiner = ": " if self._top else "."
        return ExecutiveError(f"{self._where}{joiner}{key}: {message}")

    def get(self, key: str) -> object:
        """Return the raw value of ``key`` (None when absent)."""
        return self._data.get(key)

    def string(self, key: str, required: bool = False) -> str | None:
        """Return a non-empty string field, or None when absent and not required."""
        value = self._data.get(key)
        if value is None and not required:
            return None
        if value is None:
            raise self._error(key, "missing required field")
        if not isinstance(value, str) or not value:
            raise self._error(key, f"expected a non-empty string, got {_short(value)}")
        return value

    def integer(self, key: str) -> int | None:
        """Return an integer field, or None when absent."""
        value = self._data.get(key)
        if value is not None and (not isinstance(value, int) or isinstance(value, bool)):
            raise self._error(key, f"expected an integer, got {_short(value)}")
        return value

    def number(self, key: str) -> float | None:
        """Return a number field as stored (an int stays an int), or None when absent."""
        value = self._data.get(key)
        if value is not None and (not isinstance(value, int | float) or isinstance(value, bool)):
            raise self._error(key, f"expected a number, got {_short(value)}")
        return value

    def boolean(self, key: str) -> bool | None:
        """Return a boolean field, or None when absent."""
        value = self._data.get(key)
        if value is not None and not isinstance(value, bool):
            raise self._error(key, f"expected true or false, got {_short(value)}")
        return value

    def truth(self, key: str) -> Construction | None:
        """Return a designated pair ``{action_part, handle[, tool]}``, or None when absent."""
        value = self._data.get(key)
        if value is None:
            return None
        pair = _Fields(value, f"{self._where}.{key}", {"action_part", "handle", "tool"})
        action_part, handle = pair.string("action_part", True), pair.string("handle", True)
        return Construction(action_part or "", handle or "", pair.string("tool"))

    def names(self, key: str) -> tuple[str, ...] | None:
        """Return a list-of-strings field as a tuple, or None when absent."""
        value = self._data.get(key)
        if value is None:
            return None
        if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
            raise self._error(key, f"expected a list of names, got {_short(value)}")
        return tuple(value)

    def _items(self, key: str, allowed: set[str]) -> list[_Fields] | None:
        """Return a list-of-objects field as checked fields, or None when absent."""
        value = self._data.get(key)
        if value is None:
            return None
        if not isinstance(value, list):
            raise self._error(key, f"expected a list, got {_short(value)}")
        return [_Fields(v, f"{self._where}.{key}[{i}]", allowed) for i, v in enumerate(value)]

    def scene_objects(self, key: str) -> tuple[SceneObject, ...] | None:
        """Return ``[{"name", "family"}]``, or None when absent."""
        items = self._items(key, {"name", "family"})
        if items is None:
            return None
        objects = []
        for i, item in enumerate(items):
            try:
                objects.append(SceneObject(item.string("name", True) or "",
                                           item.string("family", True) or ""))  # fmt: skip
            except ValueError as exc:
                raise self._error(f"{key}[{i}].family", str(exc).split(": ", 1)[1]) from None
        return tuple(objects)

    def working_pairs(self, key: str) -> tuple[WorkingPair, ...] | None:
        """Return ``[{"tool", "action_part", "handle", "success_rate"}]``, or None when absent."""
        items = self._items(key, {"tool", "action_part", "handle", "success_rate"})
        if items is None:
            return None
        pairs = []
        for i, item in enumerate(items):
            rate = item.number("success_rate")
            if rate is None:
                raise item._error("success_rate", "missing required field")
            try:
                tool, part = item.string("tool", True) or "", item.string("action_part", True) or ""
                pairs.append(
                    WorkingPair(tool, part, item.string("handle", True) or "", float(rate))
                )
            except ValueError as exc:
                raise self._error(f"{key}[{i}].success_rate", str(exc).split(": ", 1)[1]) from None
        return tuple(pairs)

    def faults(self, key: str) -> SensorFaults | None:
        """Return injected faults ``{spectra, undeclared_magnets}``, or None when absent."""
        value = self._data.get(key)
        if value is None:
            return None
        where = f"{self._where}.{key}"
        fields = _Fields(value, where, {"spectra", "undeclared_magnets"})
        spectra = fields.get("spectra") or {}
        magnets = fields.get("undeclared_magnets") or []
        if not isinstance(spectra, dict) or not all(
            isinstance(k, str) and isinstance(v, str) for k, v in spectra.items()
        ):
            raise ExecutiveError(f"{where}.spectra: expected names to materials, got {spectra!r}")
        if not isinstance(magnets, list) or not all(isinstance(m, str) for m in magnets):
            raise ExecutiveError(
                f"{where}.undeclared_magnets: expected a list of names, got {magnets!r}"
            )
        return SensorFaults(spectra=spectra, undeclared_magnets=tuple(magnets))


def _short(value: object) -> str:
    """Return ``repr(value)`` cut to one short line for messages."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
